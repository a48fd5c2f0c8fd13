"""The native vector env: N envs stepped in Rust per call."""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _core
from .env import TILE_PIXELS, check_render_mode, check_seed, check_tile_size, observation_space

_MODES = {
    AutoresetMode.NEXT_STEP: "next_step",
    AutoresetMode.SAME_STEP: "same_step",
    AutoresetMode.DISABLED: "disabled",
}


class MiniGridVectorEnv(VectorEnv):
    """``num_envs`` copies of one task, equal to ``gymnasium.vector.SyncVectorEnv`` over
    ``MiniGridEnv`` (same observations, rewards, flags, infos and autoreset), but stepped in
    Rust with the batch written straight into numpy arrays.

    ``autoreset_mode`` is Gymnasium's (``NEXT_STEP`` by default, ``SAME_STEP``, ``DISABLED``).
    ``copy=False`` returns the env's own arrays, rewritten by the next call; with ``copy=True``
    (the default) the arrays returned are the caller's and no call changes them (each step
    writes new ones, or again the last ones if the caller has dropped every reference to
    them), at about the same speed.
    ``num_threads > 1`` steps contiguous runs of envs on that many threads (the results are
    the same: each env only touches its own state).
    Observations are ``{"image": uint8 (N, 7, 7, 3), "direction": int64 (N,), "mission":
    tuple of N str}``.

    ``render_mode="rgb_array"``: ``render()`` returns each env's frame (a tuple, as
    ``SyncVectorEnv`` does), drawn in Rust in one batch; ``get_frames(highlight, tile_size,
    agent_pov)`` returns that batch as one ``(N, height, width, 3)`` uint8 array.
    """

    def __init__(
        self,
        env_id: str,
        num_envs: int = 1,
        variant: str = "reference",
        fully_observed: bool = False,
        autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
        copy: bool = True,
        render_mode: str | None = None,
        num_threads: int = 1,
        highlight: bool = True,
        tile_size: int = TILE_PIXELS,
        agent_pov: bool = False,
    ) -> None:
        mode = AutoresetMode(autoreset_mode)
        check_render_mode(render_mode, ["rgb_array"])
        self.highlight = bool(highlight)
        self.tile_size = check_tile_size(tile_size)
        self.agent_pov = bool(agent_pov)
        self._core = _core.VecEnv(
            env_id, num_envs, variant, fully_observed, _MODES[mode], num_threads
        )
        self.metadata = {"autoreset_mode": mode, "render_modes": ["rgb_array"], "render_fps": 10}
        self.render_mode = render_mode
        self.num_envs = num_envs
        self.copy = copy
        single = _core.Env(env_id, variant, fully_observed)
        self.single_observation_space = observation_space(single)
        self.single_action_space = spaces.Discrete(7)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.env_id = env_id
        self.variant = variant
        self.fully_observed = fully_observed

    def _pack(self, batch: tuple) -> tuple:
        image, direction, mission, reward, terminated, truncated, finals = batch
        obs = {"image": image, "direction": direction, "mission": mission}
        infos: dict[str, Any] = {}
        for i, fimage, fdir, fmission in finals:
            final = {"image": fimage, "direction": fdir, "mission": fmission}
            infos = self._add_info(infos, {"final_obs": final, "final_info": {}}, i)
        return obs, reward, terminated, truncated, infos

    def reset(
        self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, Any], dict[str, Any]]:
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, (int, np.integer)):
            seeds = [int(seed) + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
        if len(seeds) != self.num_envs:
            raise ValueError(
                f"If seeds are passed as a list the length must match num_envs={self.num_envs} "
                f"but got length={len(seeds)}."
            )
        for s in seeds:
            if s is not None and (not isinstance(s, (int, np.integer)) or s < 0):
                raise ValueError(f"seed {s!r} is not a non-negative integer")
            check_seed(s)
        mask = None
        if options is not None and "reset_mask" in options:
            m = options["reset_mask"]
            if not isinstance(m, np.ndarray) or m.dtype != np.bool_ or m.shape != (self.num_envs,):
                raise ValueError(
                    f"`options['reset_mask']` must be a numpy bool array of shape ({self.num_envs},)"
                )
            mask = [bool(x) for x in m]
        batch = self._core.reset([None if s is None else int(s) for s in seeds], mask, self.copy)
        obs, _, _, _, infos = self._pack(batch)
        return obs, infos

    def step(self, actions: Any) -> tuple[dict[str, Any], Any, Any, Any, dict[str, Any]]:
        a = np.ascontiguousarray(actions, dtype=np.int64).reshape(-1)
        return self._pack(self._core.step(a, self.copy))

    def get_frames(
        self, highlight: bool = True, tile_size: int = TILE_PIXELS, agent_pov: bool = False
    ) -> np.ndarray:
        """Every env's ``get_frame(highlight, tile_size, agent_pov)`` as one ``(num_envs,
        height, width, 3)`` uint8 array (a new one each call)."""
        return self._core.get_frames(bool(highlight), check_tile_size(tile_size), bool(agent_pov))

    def render(self) -> tuple[np.ndarray, ...] | None:
        """With ``render_mode="rgb_array"``, each env's frame (views of one new batch array),
        as ``SyncVectorEnv.render`` returns them; ``None`` otherwise."""
        if self.render_mode != "rgb_array":
            return None
        return tuple(self.get_frames(self.highlight, self.tile_size, self.agent_pov))
