"""The single Gymnasium env: minigrid 3.2.0's ``MiniGridEnv`` interface, stepped in Rust."""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from . import _core

_SEED_LIMIT = 2**64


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
    minigrid's ``FullyObsWrapper``. ``render_mode="ansi"`` renders the reference's
    ``pprint_grid()`` text.

    The exact state can be read (``get_state``) and set (``set_state``), to replay traces.
    """

    metadata = {"render_modes": ["ansi"], "render_fps": 10}

    def __init__(
        self,
        env_id: str,
        variant: str = "reference",
        render_mode: str | None = None,
        fully_observed: bool = False,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode {render_mode!r} is not supported: use None or 'ansi'"
            )
        self._core = _core.Env(env_id, variant, fully_observed)
        self.env_id = env_id
        self.variant = variant
        self.render_mode = render_mode
        self.fully_observed = fully_observed
        self.action_space = spaces.Discrete(7)
        self.observation_space = observation_space(self._core)
        self.reward_range = (0, 1)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        # Gymnasium checks the seed and keeps `np_random` as the reference does; the layout
        # itself is drawn in Rust from the same PCG64 stream.
        super().reset(seed=seed)
        check_seed(seed)
        return self._core.reset(seed), {}

    def step(self, action: Any) -> tuple[dict[str, Any], Any, bool, bool, dict[str, Any]]:
        return self._core.step(action)

    def render(self) -> str | None:
        if self.render_mode == "ansi":
            return self._core.render_ascii()
        if self.render_mode is None:
            gymnasium.logger.warn(
                "You are calling render method without specifying any render mode: "
                "make the env with render_mode='ansi'"
            )
        return None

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
