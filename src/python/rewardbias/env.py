"""The single Gymnasium env: minigrid 3.2.0's ``MiniGridEnv`` interface, stepped in Rust."""

from __future__ import annotations

from enum import IntEnum
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from . import _core
from .errors import ReadOnlyError
from .grid import GridView, Snapshot, cell

_SEED_LIMIT = 2**64

#: minigrid's ``TILE_PIXELS``: the default tile size of frames.
TILE_PIXELS = 32
#: The largest tile size frames accept.
MAX_TILE_SIZE = 256
#: minigrid's ``DIR_TO_VEC``.
DIR_TO_VEC = (np.array((1, 0)), np.array((0, 1)), np.array((-1, 0)), np.array((0, -1)))


class Actions(IntEnum):
    """minigrid's ``Actions``."""

    left = 0
    right = 1
    forward = 2
    pickup = 3
    drop = 4
    toggle = 5
    done = 6


#: The reference env's attributes that are views of the Rust state here.
_STATE_ATTRS = frozenset(
    {
        "grid", "agent_pos", "agent_dir", "carrying", "mission", "max_steps", "step_count",
        "width", "height", "agent_view_size", "see_through_walls", "dir_vec", "right_vec",
        "front_pos", "steps_remaining",
    }
)


def check_render_mode(render_mode: str | None, modes: list[str]) -> None:
    """A render mode the env has, or a ``ValueError`` naming the ones it has."""
    if render_mode is None or render_mode in modes:
        return
    if render_mode == "human":
        raise ValueError(
            "render_mode 'human' (a pygame window) is not supported: use render_mode='rgb_array' "
            "and wrap the env in gymnasium.wrappers.HumanRendering to see it in a window"
        )
    raise ValueError(
        f"render_mode {render_mode!r} is not supported: use None or one of "
        + ", ".join(repr(m) for m in modes)
    )


def check_tile_size(tile_size: Any) -> int:
    """A tile size in 1..=256, or a ``ValueError`` naming the range."""
    if isinstance(tile_size, (bool, np.bool_)) or not isinstance(tile_size, (int, np.integer)):
        raise ValueError(
            f"tile_size {tile_size!r} is not an integer: use 1 <= tile_size <= {MAX_TILE_SIZE} "
            f"(the reference's default is {TILE_PIXELS})"
        )
    if not 1 <= tile_size <= MAX_TILE_SIZE:
        raise ValueError(
            f"tile_size {tile_size} is out of range: use 1 <= tile_size <= {MAX_TILE_SIZE} "
            f"(the reference's default is {TILE_PIXELS})"
        )
    return int(tile_size)


def _mission_space(missions: list[str]) -> spaces.Text:
    chars = "".join(sorted({c for m in missions for c in m}))
    return spaces.Text(
        max_length=max(len(m) for m in missions),
        min_length=1,
        charset=chars,
    )


def observation_space(core: Any) -> spaces.Dict:
    """The reference's dict space: ``image`` uint8, ``direction`` 0..3, ``mission`` text."""
    return spaces.Dict(
        {
            "image": spaces.Box(
                low=0, high=255, shape=core.image_shape, dtype=np.uint8
            ),
            "direction": spaces.Discrete(4),
            "mission": _mission_space(list(core.missions)),
        }
    )


def check_seed(seed: int | None) -> None:
    """Gymnasium has checked that a seed is a non-negative int; the Rust RNG takes 64 bits."""
    if seed is not None and seed >= _SEED_LIMIT:
        raise ValueError(f"seed {seed} is too large: use 0 <= seed < 2**64")


class MiniGridEnv(gymnasium.Env):
    """One of the five MiniGrid tasks, bit-exact with minigrid 3.2.0 (``variant="reference"``)
    or following the paper authors' fork (``variant="paper"``).

    Observations, rewards, flags, ``info`` and ``reset(seed=...)`` layouts are those of
    ``gymnasium.make(env_id)`` from minigrid 3.2.0. ``fully_observed=True`` gives the image of
    minigrid's ``FullyObsWrapper``.

    ``render_mode="rgb_array"`` renders minigrid's frames pixel for pixel (``get_frame``, with
    the env's ``highlight``, ``tile_size`` and ``agent_pov`` as in minigrid);
    ``render_mode="ansi"`` renders the reference's ``pprint_grid()`` text.

    minigrid's attributes that its wrappers read (``grid``, ``agent_pos``, ``agent_dir``,
    ``carrying``, ``mission``, ``gen_obs_grid``, ``get_frame``, ...) are read-only views of
    the Rust state (docs/wrappers.md); writing one raises ``ReadOnlyError``. The exact state
    can be read (``get_state``) and set (``set_state``), to replay traces.
    """

    metadata = {"render_modes": ["ansi", "rgb_array"], "render_fps": 10}
    actions = Actions

    def __init__(
        self,
        env_id: str,
        variant: str = "reference",
        render_mode: str | None = None,
        fully_observed: bool = False,
        highlight: bool = True,
        tile_size: int = TILE_PIXELS,
        agent_pov: bool = False,
    ) -> None:
        check_render_mode(render_mode, self.metadata["render_modes"])
        self._core = _core.Env(env_id, variant, fully_observed)
        self.env_id = env_id
        self.variant = variant
        self.render_mode = render_mode
        self.fully_observed = fully_observed
        self.highlight = bool(highlight)
        self.tile_size = check_tile_size(tile_size)
        self.agent_pov = bool(agent_pov)
        self.action_space = spaces.Discrete(7)
        self.observation_space = observation_space(self._core)
        self.reward_range = (0, 1)
        object.__setattr__(self, "_grid", GridView(self, self._core.width, self._core.height))

    def __setattr__(self, name: str, value: Any) -> None:
        if name in _STATE_ATTRS:
            raise ReadOnlyError(
                f"cannot set {name}: it is a read-only view of the env's Rust state; change the "
                "state with env.unwrapped.set_state(...) (see get_state()), or use minigrid's own "
                "env for a wrapper that writes it"
            )
        object.__setattr__(self, name, value)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        # Gymnasium checks the seed and keeps `np_random` as the reference does; the layout
        # itself is drawn in Rust from the same PCG64 stream, and `np_random` is kept at the
        # same place in that stream as the reference's (which draws the layout from it), so
        # that wrappers drawing from it (StochasticActionWrapper) draw what they would there.
        super().reset(seed=seed)
        check_seed(seed)
        if seed is None and self._np_random is not None:
            self._rng_to_core()
        obs = self._core.reset(seed)
        self._rng_from_core()
        return obs, {}

    def _rng_to_core(self) -> None:
        st = self._np_random.bit_generator.state
        if st.get("bit_generator") == "PCG64":
            self._core.set_rng_state(
                st["state"]["state"], st["state"]["inc"], bool(st["has_uint32"]), st["uinteger"]
            )

    def _rng_from_core(self) -> None:
        if self._np_random is None:
            self._np_random = np.random.Generator(np.random.PCG64())
        bg = self._np_random.bit_generator
        if not isinstance(bg, np.random.PCG64):
            return
        s, inc, has, u = self._core.rng_state()
        bg.state = {
            "bit_generator": "PCG64",
            "state": {"state": s, "inc": inc},
            "has_uint32": int(has),
            "uinteger": u,
        }

    def step(self, action: Any) -> tuple[dict[str, Any], Any, bool, bool, dict[str, Any]]:
        return self._core.step(action)

    def render(self) -> str | np.ndarray | None:
        if self.render_mode == "rgb_array":
            return self.get_frame(self.highlight, self.tile_size, self.agent_pov)
        if self.render_mode == "ansi":
            return self._core.render_ascii()
        if self.render_mode is None:
            gymnasium.logger.warn(
                "You are calling render method without specifying any render mode: "
                "make the env with render_mode='rgb_array' or 'ansi'"
            )
        return None

    def get_frame(
        self, highlight: bool = True, tile_size: int = TILE_PIXELS, agent_pov: bool = False
    ) -> np.ndarray:
        """minigrid's ``get_frame``: the RGB frame ``(height, width, 3)`` uint8 of the whole grid
        (the agent's view lightened if ``highlight``) or of the agent's 7x7 view
        (``agent_pov``), pixel for pixel as minigrid 3.2.0 draws it."""
        return self._core.get_frame(bool(highlight), check_tile_size(tile_size), bool(agent_pov))

    def get_full_render(self, highlight: bool, tile_size: int) -> np.ndarray:
        """minigrid's ``get_full_render``."""
        return self.get_frame(highlight, tile_size, False)

    def get_pov_render(self, tile_size: int) -> np.ndarray:
        """minigrid's ``get_pov_render``."""
        return self.get_frame(True, tile_size, True)

    def gen_obs_grid(self, agent_view_size: int | None = None) -> tuple[GridView, np.ndarray]:
        """minigrid's ``gen_obs_grid``: the agent's view as a read-only grid (invisible cells
        empty, the agent's cell holding what it carries) and its visibility mask, for any odd
        view size (``ViewSizeWrapper``)."""
        n = agent_view_size or self.agent_view_size
        if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
            raise ValueError(f"agent_view_size {n!r} is not an integer: use an odd size >= 3")
        enc, mask = self._core.gen_obs_grid(int(n))
        return GridView(Snapshot(enc), int(n), int(n)), mask

    def pprint_grid(self) -> str:
        """The reference's ``pprint_grid()``: two letters a cell, the agent as ``>>``, ``VV``,
        ``<<`` or ``^^`` (what ``render()`` returns with ``render_mode="ansi"``)."""
        return self._core.render_ascii()

    # The reference env's attributes, read-only here.
    @property
    def width(self) -> int:
        return self._core.width

    @property
    def height(self) -> int:
        return self._core.height

    @property
    def max_steps(self) -> int:
        return self._core.max_steps

    @property
    def agent_pos(self) -> tuple[int, int]:
        return self._core.agent_pos

    @property
    def agent_dir(self) -> int:
        return self._core.agent_dir

    @property
    def step_count(self) -> int:
        return self._core.step_count

    @property
    def mission(self) -> str:
        return self._core.mission

    @property
    def see_through_walls(self) -> bool:
        return self._core.see_through_walls

    @property
    def agent_view_size(self) -> int:
        return 7

    def _grid_encoding(self) -> np.ndarray:
        return self._core.grid_encode()

    def _grid_version(self) -> int:
        return self._core.version

    @property
    def grid(self) -> GridView:
        """The grid as a read-only ``Grid`` (``width``, ``height``, ``get``, ``encode``, ``grid``),
        always showing the current state; its cells are read-only snapshots."""
        return self._grid

    @property
    def carrying(self) -> Any:
        """The carried object (a read-only cell), or ``None``."""
        c = self._core.carrying
        return None if c is None else cell(c)

    @property
    def dir_vec(self) -> np.ndarray:
        return DIR_TO_VEC[self._core.agent_dir]

    @property
    def right_vec(self) -> np.ndarray:
        dx, dy = self.dir_vec
        return np.array((-dy, dx))

    @property
    def front_pos(self) -> np.ndarray:
        return self._core.agent_pos + self.dir_vec

    @property
    def steps_remaining(self) -> int:
        return self._core.max_steps - self._core.step_count

    def get_state(self) -> dict[str, Any]:
        """The exact state: ``grid`` (uint8 ``W x H x 3``, ``grid[x][y] = [type, color, state]``
        as the reference's ``grid.encode()``, without the agent), ``agent_pos`` ``(x, y)``,
        ``agent_dir``, ``carrying`` (a triple or ``None``), ``step_count``, ``mission``, and
        ``target_pos`` (GoToDoor's target door, else ``None``)."""
        grid, pos, d, carrying, steps, target = self._core.get_state()
        return {
            "grid": grid,
            "agent_pos": pos,
            "agent_dir": d,
            "carrying": carrying,
            "step_count": steps,
            "mission": self._core.mission,
            "target_pos": target,
        }

    def set_state(
        self,
        grid: Any,
        agent_pos: tuple[int, int],
        agent_dir: int,
        carrying: tuple[int, int, int] | None = None,
        step_count: int = 0,
        target_pos: tuple[int, int] | None = None,
        **_ignored: Any,
    ) -> dict[str, Any]:
        """Puts the env in a state as ``get_state`` returns it (extra keys such as
        ``mission`` are ignored: the mission follows from the state). Returns its observation.
        Raises ``ValueError`` naming the field for an invalid state."""
        g = np.asarray(grid)
        if not np.issubdtype(g.dtype, np.integer):
            raise ValueError(f"grid has dtype {g.dtype}: use integer (type, color, state) triples")
        if g.ndim != 3:
            raise ValueError(
                f"grid has shape {list(g.shape)}; use W x H x 3 (grid[x][y] = [type, color, state])"
            )
        c = None if carrying is None else tuple(int(v) for v in carrying)
        t = None if target_pos is None else (int(target_pos[0]), int(target_pos[1]))
        return self._core.set_state(
            np.ascontiguousarray(g, dtype=np.int64),
            (int(agent_pos[0]), int(agent_pos[1])),
            int(agent_dir),
            c,
            int(step_count),
            t,
        )
