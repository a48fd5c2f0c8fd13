"""rewardbias: MiniGrid bit-exact with minigrid 3.2.0 as fast Gymnasium envs, and the certified
exact analysis of how GAIL's reward function biases imitation learning.

``import rewardbias`` registers, for each of the five tasks, ``rewardbias/<minigrid id>``
(minigrid 3.2.0 exactly) and ``rewardbias/<minigrid id without -v0>-paper-v0`` (the paper
authors' variant), each with a native vector env for ``gymnasium.make_vec``.
"""

from __future__ import annotations

import gymnasium

from . import _core
from .analysis import Pairs, pairs, predict, solve_table, verify
from .env import MiniGridEnv
from .errors import InvalidAction
from .phase import phase
from .mdp import MDP, mdp_from_env, mdp_from_gymnasium, mdp_from_table
from .vector import MiniGridVectorEnv

__version__ = _core.__version__

_core._set_invalid_action_error(InvalidAction)

NAMESPACE = "rewardbias"

#: The minigrid ids of the five tasks.
TASKS = tuple(_core.gym_ids())


def env_id(task: str, variant: str = "reference") -> str:
    """The registered id of a task (a minigrid id) in a variant."""
    if variant == "reference":
        return f"{NAMESPACE}/{task}"
    if variant == "paper":
        return f"{NAMESPACE}/{task[: -len('-v0')]}-paper-v0"
    raise ValueError(f"unknown variant '{variant}': use paper or reference")


#: Every registered id.
ENV_IDS = tuple(env_id(t, v) for t in TASKS for v in ("reference", "paper"))


def _register() -> None:
    for task in TASKS:
        for variant in ("reference", "paper"):
            eid = env_id(task, variant)
            if eid in gymnasium.registry:
                continue
            gymnasium.register(
                id=eid,
                entry_point="rewardbias.env:MiniGridEnv",
                vector_entry_point="rewardbias.vector:MiniGridVectorEnv",
                kwargs={"env_id": task, "variant": variant},
            )


_register()

__all__ = [
    "ENV_IDS",
    "TASKS",
    "InvalidAction",
    "MiniGridEnv",
    "MiniGridVectorEnv",
    "Pairs",
    "env_id",
    "pairs",
    "phase",
    "solve_table",
    "predict",
    "verify",
]
