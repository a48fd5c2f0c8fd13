"""The reward-bias phase diagram from Python: ``phase`` runs ``rewardbias phase --format json``
in-process and returns its lines as numpy arrays plus the exact breakpoints and boundaries."""

from __future__ import annotations

import json
import os
import tempfile
from fractions import Fraction
from typing import Any, Iterable

import numpy as np

from . import _core
from ._args import names as _names, num as _num


def _list(x: str | Iterable[Any] | int, sep: str = ",") -> str:
    """A grid as the command line reads it: a string as is, an int as N, a list joined
    (``Fraction`` as ``a/b``, a ``(p, q)`` pair as ``p:q``)."""
    if isinstance(x, (str, int)):
        return str(x)

    def one(v: Any) -> str:
        if isinstance(v, tuple):
            return f"{int(v[0])}:{int(v[1])}"
        return _num(v)

    return sep.join(one(v) for v in x)


def _success(s: dict[str, Any]) -> tuple[Fraction, Fraction]:
    return Fraction(s["min_exact"]), Fraction(s["max_exact"])


def phase(
    env: str | Iterable[str] | None = None,
    support: str | Iterable[str] | None = None,
    gammas: str | int | Iterable[Any] | None = None,
    thetas: str | int | Iterable[Any] | None = None,
    directions: str | Iterable[Any] | None = None,
    absorbing: str | tuple[int, int] | None = None,
    variant: str | None = None,
    expert: str | None = None,
    mdp: Any = None,
) -> dict[str, Any]:
    """The phase diagram exactly as ``rewardbias phase --format json`` with the same flags
    (``None``: the command line's default, e.g. 64 gamma and 64 direction lines, the paper
    variant, ``first`` expert).

    ``gammas``: N, ``"LO:HI:N"``, or an increasing list of rationals; ``thetas``: N or a list
    of integer directions ``(p, q)`` in increasing angle; ``directions``: extra direction lines
    as ``(p, q)`` pairs; ``absorbing``: ``(b, p)`` or ``"b:p"``.

    Returns ``{"gammas", "thetas", "directions", "tasks", "json"}``: ``gammas`` and ``thetas``
    (radians) as float arrays, ``directions`` the grid's exact ``(p, q)`` integers, and per
    task and support a dict with ``env``, ``support``, ``success_min`` / ``success_max``
    (float arrays of shape ``(len(gammas), len(thetas))``, exact at every grid point),
    ``breakpoints`` (per gamma line: ``(p, q, (min, max) before, (min, max) after)`` with
    integers and ``Fraction``s), ``boundaries`` (the JSON's, with the ray's polynomials as
    integer lists, lowest degree first) and ``direction_lines`` (the JSON's). ``json`` is the
    parsed document itself. Bad input raises ``ValueError`` with the command line's message.

    ``mdp``: your own deterministic finite MDP instead of the tasks (``phase --mdp``,
    docs/mdp-format.md): a file path or a ``rewardbias.MDP`` (``mdp_from_table``,
    ``mdp_from_gymnasium``, ``mdp_from_env``); its task's ``env`` is the MDP's name. A
    stochastic MDP raises ``ValueError``.
    """
    if isinstance(absorbing, tuple):
        absorbing = f"{int(absorbing[0])}:{int(absorbing[1])}"
    args = (
        _names(env),
        _names(support),
        variant,
        expert,
        None if gammas is None else _list(gammas),
        None if thetas is None else _list(thetas),
        absorbing,
        None if directions is None else _list(directions),
    )
    if mdp is None:
        text = _core.phase_json(*args)
    elif isinstance(mdp, (str, os.PathLike)):
        text = _core.phase_json(*args, os.fspath(mdp))
    else:
        with tempfile.TemporaryDirectory() as d:
            path = os.path.join(d, f"{getattr(mdp, 'name', 'mdp')}.json".replace("/", "_"))
            mdp.write(path)
            text = _core.phase_json(*args, path)
    doc = json.loads(text)
    tasks = []
    for t in doc["tasks"]:
        lines = t["gamma_lines"]
        tasks.append(
            {
                "env": t["env"],
                "support": t["support"],
                "success_min": np.array([g["success_on_thetas"]["min"] for g in lines], dtype=float),
                "success_max": np.array([g["success_on_thetas"]["max"] for g in lines], dtype=float),
                "breakpoints": [
                    [
                        (int(b["p"]), int(b["q"]), _success(b["success_before"]), _success(b["success_after"]))
                        for b in g["breakpoints"]
                    ]
                    for g in lines
                ],
                "boundaries": [
                    dict(
                        b,
                        ray={k: [int(c) for c in v] for k, v in b["ray"].items()},
                        gamma_lines=dict(
                            b["gamma_lines"],
                            first=Fraction(b["gamma_lines"]["first"]),
                            last=Fraction(b["gamma_lines"]["last"]),
                        ),
                    )
                    for b in t["boundaries"]
                ],
                "direction_lines": t["direction_lines"],
            }
        )
    return {
        "gammas": np.array([float(Fraction(g)) for g in doc["gammas"]]),
        "thetas": np.array([d["theta"] for d in doc["thetas"]]),
        "directions": [(int(d["p"]), int(d["q"])) for d in doc["thetas"]],
        "tasks": tasks,
        "json": doc,
    }
