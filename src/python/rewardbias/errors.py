"""Exceptions raised by rewardbias."""

from __future__ import annotations

import gymnasium


class InvalidAction(gymnasium.error.InvalidAction, ValueError):
    """An action outside 0..=6.

    Both a ``gymnasium.error.InvalidAction`` and a ``ValueError`` (what minigrid raises for an
    unknown action), so either ``except`` clause catches it.
    """
