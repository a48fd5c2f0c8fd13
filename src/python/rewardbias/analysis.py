"""The exact analysis from Python: ``verify`` returns what ``rewardbias verify --format json``
prints, parsed."""

from __future__ import annotations

import json
from fractions import Fraction
from typing import Any, Iterable

from . import _core

#: Keys whose string values are exact rationals ("a/b" or an integer), besides every key
#: ending in ``_exact``.
RATIONAL_KEYS = frozenset(
    {"gamma", "reward_scale", "eps", "dac_absorbing_reward", "probability"}
)


def _rationals(x: Any) -> Any:
    if isinstance(x, dict):
        return {
            k: Fraction(v)
            if isinstance(v, str) and (k in RATIONAL_KEYS or k.endswith("_exact"))
            else _rationals(v)
            for k, v in x.items()
        }
    if isinstance(x, list):
        return [_rationals(v) for v in x]
    return x


def _names(x: str | Iterable[str] | None) -> list[str]:
    if x is None:
        return []
    if isinstance(x, str):
        return [x]
    return [str(v) for v in x]


def verify(
    gamma: str | int | float | Fraction = "0.99",
    env: str | Iterable[str] | None = None,
    reward: str | Iterable[str] | None = None,
    variant: str = "paper",
    horizon: str | int = "infinite",
    expert: str = "first",
    thresholds: bool = False,
    reward_scale: str | int | Fraction = "1",
    eps: str | Fraction | None = None,
    dac_absorbing: str | int | Fraction | None = None,
    rationals: str = "fraction",
) -> dict[str, Any]:
    """The certified exact analysis, exactly as ``rewardbias verify --format json`` with the
    same flags (``env`` and ``reward`` take one name or a list; all by default).

    Numbers given as strings are read exactly as on the command line ("0.99" is 99/100);
    a ``Fraction`` is passed as ``a/b``; a float is passed by its ``repr``.

    Returns the JSON object as Python data. With ``rationals="fraction"`` (the default) every
    exact rational -- ``gamma``, ``reward_scale``, ``eps``, ``dac_absorbing_reward``,
    ``probability`` and every key ending in ``_exact`` -- is a ``fractions.Fraction``; with
    ``rationals="str"`` they stay the JSON's strings ("99/100"), so the result equals
    ``json.loads`` of the command's output. Bad input raises ``ValueError`` with the command
    line's message.
    """
    if rationals not in ("fraction", "str"):
        raise ValueError(f"rationals={rationals!r}: use 'fraction' or 'str'")

    def num(v: Any) -> str:
        if isinstance(v, Fraction):
            return f"{v.numerator}/{v.denominator}"
        return str(v)

    text = _core.verify_json(
        num(gamma),
        _names(env),
        _names(reward),
        str(variant),
        str(horizon),
        str(expert),
        bool(thresholds),
        num(reward_scale),
        None if eps is None else num(eps),
        None if dac_absorbing is None else num(dac_absorbing),
    )
    data = json.loads(text)
    return _rationals(data) if rationals == "fraction" else data
