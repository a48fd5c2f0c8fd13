"""Exceptions raised by rewardbias."""

from __future__ import annotations

import gymnasium


class InvalidAction(gymnasium.error.InvalidAction, ValueError):
    """An action outside 0..=6.

    Both a ``gymnasium.error.InvalidAction`` and a ``ValueError`` (what minigrid raises for an
    unknown action), so either ``except`` clause catches it.
    """


class ReadOnlyError(AttributeError):
    """A write to a rewardbias env's state through minigrid's attributes (``env.agent_pos =
    ...``, ``env.grid.set(...)``, ``door.is_open = True``): the env is stepped in Rust and its
    Python attributes are read-only views. Change the state with ``set_state``."""
