"""How the Python functions hand their arguments to the command line's own flags in
``_core``: names as lists, numbers as the text the command line reads exactly."""

from __future__ import annotations

from fractions import Fraction
from typing import Any, Iterable


def names(x: str | Iterable[str] | None) -> list[str]:
    """One name or a list of names as a list (``None``: the empty list, the flag's default)."""
    if x is None:
        return []
    if isinstance(x, str):
        return [x]
    return [str(v) for v in x]


def num(v: Any) -> str:
    """A number as the command line reads it: a ``Fraction`` as ``a/b``, anything else by
    ``str`` (a float's ``str`` is its shortest round-trip repr)."""
    if isinstance(v, Fraction):
        return f"{v.numerator}/{v.denominator}"
    return str(v)


def opt_num(v: Any) -> str | None:
    """:func:`num`, with ``None`` (not given: the command line's default) kept."""
    return None if v is None else num(v)


def opt_str(v: Any) -> str | None:
    """``str``, with ``None`` (not given: the command line's default) kept."""
    return None if v is None else str(v)
