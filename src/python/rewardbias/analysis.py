"""The exact analysis from Python: ``verify`` returns what ``rewardbias verify --format json``
prints, parsed; ``pairs`` gives a task's state-action pairs as numpy arrays (the ids of
``rewardbias states --pairs``) and ``solve_table`` solves it exactly under a user's per-pair
table (``verify --reward-table``)."""

from __future__ import annotations

import json
import os
import re
import tempfile
from fractions import Fraction
from pathlib import Path
from typing import Any, Iterable, Mapping, Union

import numpy as np

from . import _core
from ._args import names as _names, num as _num, opt_num as _opt_num, opt_str as _opt_str

#: Keys whose string values are exact rationals ("a/b" or an integer), besides every key
#: ending in ``_exact``.
RATIONAL_KEYS = frozenset(
    {"gamma", "reward_scale", "eps", "dac_absorbing_reward", "probability", "d_off"}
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


def verify(
    gamma: str | int | float | Fraction | None = None,
    env: str | Iterable[str] | None = None,
    reward: str | Iterable[str] | None = None,
    variant: str | None = None,
    horizon: str | int | None = None,
    expert: str | None = None,
    thresholds: bool = False,
    reward_scale: str | int | Fraction | None = None,
    eps: str | Fraction | None = None,
    dac_absorbing: str | int | Fraction | None = None,
    rationals: str = "fraction",
    discriminator: str | None = None,
    d_off: str | Fraction | None = None,
    mdp: Any = None,
) -> dict[str, Any]:
    """The certified exact analysis, exactly as ``rewardbias verify --format json`` with the
    same flags (``env`` and ``reward`` take one name or a list; all by default). An argument
    left out (``None``) is the command line's default: gamma 0.99, variant paper, horizon
    infinite, expert first, reward_scale 1, discriminator action.

    Numbers given as strings are read exactly as on the command line ("0.99" is 99/100);
    a ``Fraction`` is passed as ``a/b``; a float is passed by its ``repr``.

    Returns the JSON object as Python data. With ``rationals="fraction"`` (the default) every
    exact rational -- ``gamma``, ``reward_scale``, ``eps``, ``dac_absorbing_reward``,
    ``probability`` and every key ending in ``_exact`` -- is a ``fractions.Fraction``; with
    ``rationals="str"`` they stay the JSON's strings ("99/100"), so the result equals
    ``json.loads`` of the command's output. Bad input raises ``ValueError`` with the command
    line's message.

    ``discriminator`` is ``"action"``, ``"occupancy"`` or ``"equilibrium"`` (``D = 1/2`` on the
    expert's occupancy support, ``d_off`` elsewhere; without ``d_off`` every row lists its
    critical values in ``d_off_thresholds``; see ``docs/equilibrium.md``).

    ``mdp``: your own finite MDP instead of the tasks (``verify --mdp``, docs/mdp-format.md):
    a file path or a ``rewardbias.MDP`` (``mdp_from_table``, ``mdp_from_gymnasium``,
    ``mdp_from_env``); ``discriminator`` (``action``, ``occupancy`` or ``equilibrium``, with
    ``d_off``) applies to it.
    """
    if rationals not in ("fraction", "str"):
        raise ValueError(f"rationals={rationals!r}: use 'fraction' or 'str'")

    if mdp is not None:
        text = _verify_mdp(mdp, gamma, env, reward, horizon, expert, reward_scale, eps,
                           dac_absorbing, discriminator, d_off)
        data = json.loads(text)
        return _rationals(data) if rationals == "fraction" else data
    text = _core.verify_json(
        gamma=_opt_num(gamma),
        env=_names(env),
        reward=_names(reward),
        variant=_opt_str(variant),
        horizon=_opt_str(horizon),
        expert=_opt_str(expert),
        thresholds=bool(thresholds),
        reward_scale=_opt_num(reward_scale),
        eps=_opt_num(eps),
        dac_absorbing=_opt_num(dac_absorbing),
        discriminator=_opt_str(discriminator),
        d_off=_opt_num(d_off),
    )
    data = json.loads(text)
    return _rationals(data) if rationals == "fraction" else data


def _verify_mdp(mdp, gamma, env, reward, horizon, expert, reward_scale, eps, dac_absorbing,
                discriminator, d_off) -> str:
    """``verify --mdp``: ``mdp`` is a file path or a ``rewardbias.MDP`` (written to a temporary
    file first)."""
    if env is not None:
        raise ValueError("mdp=...: the MDP is the env: drop env")
    args = dict(gamma=_opt_num(gamma), reward=_names(reward), horizon=_opt_str(horizon),
                expert=_opt_str(expert), reward_scale=_opt_num(reward_scale),
                discriminator=_opt_str(discriminator), eps=_opt_num(eps),
                dac_absorbing=_opt_num(dac_absorbing), d_off=_opt_num(d_off))
    if isinstance(mdp, (str, os.PathLike)):
        return _core.verify_json(mdp=os.fspath(mdp), **args)
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, f"{getattr(mdp, 'name', 'mdp')}.json".replace("/", "_"))
        mdp.write(path)
        return _core.verify_json(mdp=path, **args)


class Pairs:
    """Every reachable state-action pair of a task, as numpy arrays (``docs/pairs.md``).

    The ids are those of ``rewardbias states --pairs`` for the same env and variant: pair
    ``id = 7 * state + action``. Per pair (length ``n_pairs = 7 * n_states``): ``id`` (int64),
    ``state`` (uint32), ``action`` (uint8, 0 left .. 6 done), ``next`` (int64, the successor
    state, ``-1`` when the step ends the episode), ``end`` (uint8: 0 none, 1 success,
    2 failure). Per state (length ``n_states``): ``image`` (uint8 ``(S, 7, 7, 3)``, minigrid's
    egocentric ``obs["image"]``), ``direction`` (uint8, ``obs["direction"]``), ``mission_id``
    (uint8, an index into ``missions``), ``full_image`` (uint8 ``(S, W, H, 3)``, as
    ``FullyObsWrapper``), ``initial_p`` (float64, the probability under ``reset``) and
    ``initial_p_exact`` (the same as exact ``"a/b"`` strings, ``"0"`` for non-initial
    states), ``shortest`` (uint8, the bitmask of the actions on a shortest path to success,
    0 if none) and ``expert`` (int8, the oracle discriminator's expert action: the
    lowest-index action of ``shortest``, as ``verify --expert first``; -1 if none).
    ``missions``: the distinct mission strings.

    Item access works too (``p["image"]``), with the names of the npz archive of
    ``states --pairs --format npz``.
    """

    #: The per-pair arrays.
    PER_PAIR = ("id", "state", "action", "next", "end")
    #: The per-state arrays.
    PER_STATE = ("image", "full_image", "direction", "mission_id", "initial_p", "shortest",
                 "expert")

    id: np.ndarray
    state: np.ndarray
    action: np.ndarray
    next: np.ndarray
    end: np.ndarray
    image: np.ndarray
    full_image: np.ndarray
    direction: np.ndarray
    mission_id: np.ndarray
    initial_p: np.ndarray
    initial_p_exact: list
    shortest: np.ndarray
    expert: np.ndarray
    missions: list

    def __init__(self, env: str, variant: str, arrays: dict) -> None:
        self.env = env
        self.variant = variant
        for k, v in arrays.items():
            if isinstance(v, np.ndarray):
                v.flags.writeable = False
            setattr(self, k, v)

    @property
    def n_states(self) -> int:
        """Number of states."""
        return len(self.direction)

    @property
    def n_pairs(self) -> int:
        """Number of pairs (``7 * n_states``)."""
        return len(self.id)

    def mission(self, state: int) -> str:
        """The mission string of a state."""
        return self.missions[int(self.mission_id[state])]

    def initial_fraction(self, state: int) -> Fraction:
        """The exact probability of a state under ``reset``."""
        return Fraction(self.initial_p_exact[state])

    def keys(self) -> tuple:
        return self.PER_PAIR + self.PER_STATE + ("initial_p_exact", "missions")

    def __getitem__(self, key: str) -> Any:
        if key not in self.keys():
            raise KeyError(key)
        return getattr(self, key)

    def __repr__(self) -> str:
        return (f"Pairs(env={self.env!r}, variant={self.variant!r}, "
                f"n_states={self.n_states}, n_pairs={self.n_pairs})")


def pairs(env: str, variant: str = "paper") -> Pairs:
    """Every reachable state-action pair of ``env`` (a task name such as ``"doorkey"`` or a
    minigrid id) under ``variant`` (``"paper"`` or ``"reference"``), with the ids of
    ``rewardbias states --env ENV --variant VARIANT --pairs``; see :class:`Pairs`.

    The pairs are un-merged: layouts that differ only by colours are listed separately, with
    their own observations (``docs/pairs.md``). Bad input raises ``ValueError``.
    """
    return Pairs(str(env), str(variant), _core.pairs_arrays(str(env), str(variant)))


#: What ``solve_table`` accepts as a table.
TableLike = Union[str, "os.PathLike[str]", Mapping[int, Any], tuple, np.ndarray, list]


def _table_lines(table: Any) -> list[str]:
    """``id,value`` lines, one per entry in the order given."""
    if isinstance(table, Mapping):
        ids, values = list(table.keys()), list(table.values())
    elif isinstance(table, tuple) and len(table) == 2:
        ids, values = table
        ids = np.asarray(ids)
        if ids.ndim != 1:
            raise ValueError(f"table ids have shape {ids.shape}: give a 1-D list of pair ids")
        ids = ids.tolist()
        values = _values_list(values, len(ids))
    else:
        values = _values_list(table, None)
        ids = range(len(values))
    if len(ids) != len(values):
        raise ValueError(
            f"table has {len(ids)} ids but {len(values)} values: give one value per id")
    out = []
    for i, v in zip(ids, values):
        if isinstance(i, (bool, np.bool_)) or not isinstance(i, (int, np.integer)):
            raise ValueError(f"table id {i!r} is not an integer: use the pair ids of pairs()")
        out.append(f"{int(i)},{_value_text(v)}")
    return out


def _values_list(values: Any, n: int | None) -> list:
    if isinstance(values, np.ndarray) or not isinstance(values, (list, tuple)):
        a = np.asarray(values)
        if a.ndim != 1:
            raise ValueError(
                f"table has shape {a.shape}: give a 1-D array of one value per pair id "
                "(length pairs(env).n_pairs), a dict {id: value} or (ids, values)")
        if a.dtype.kind not in "biuf" and a.dtype != object:
            raise ValueError(
                f"table values have dtype {a.dtype}: use numbers (floats, ints, Fractions "
                "or strings 'a/b')")
        return a.tolist()
    return list(values)


def _value_text(v: Any) -> str:
    if isinstance(v, (bool, np.bool_)):
        raise ValueError(f"table value {v!r} is a bool: use numbers")
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (int, Fraction, str)):
        return _num(v)
    raise ValueError(f"table value {v!r} is not a number: use a float, an int, a Fraction "
                     "or a string holding a decimal or a/b")


def solve_table(
    env: str,
    table: TableLike,
    kind: str = "d",
    reward: str | Iterable[str] | None = None,
    gamma: str | int | float | Fraction | None = None,
    variant: str | None = None,
    expert: str | None = None,
    reward_scale: str | int | Fraction | None = None,
    dac_absorbing: str | int | Fraction | None = None,
    rationals: str = "fraction",
    thresholds: bool = False,
) -> dict[str, Any]:
    """Solves ``env`` exactly under a per-pair table, exactly as ``rewardbias verify --env ENV
    --reward-table FILE --table-kind KIND --format json`` with the same flags (the same code),
    and returns the same structure as :func:`verify`.

    ``table`` is a 1-D array (or list) with one value per pair id ``0 .. n_pairs - 1`` of
    :func:`pairs` for the same ``env`` and ``variant``; or a dict ``{id: value}``; or a
    tuple ``(ids, values)``; or the path of a JSONL/CSV table file (``docs/pairs.md``).
    ``kind``: ``"d"`` (the discriminator's probability, in (0, 1)), ``"logit"``
    (``log D - log(1 - D)``) or ``"reward"`` (the per-step reward; needs ``reward``, the row
    it is reported as). Floats of kinds ``d`` and ``logit`` are used as the very doubles given
    (guarantee ``exact-for-doubles``); reward values are taken exactly as written, a float by
    its shortest repr (``0.1`` is 1/10; pass a ``Fraction`` or an ``"a/b"`` string otherwise).

    ``reward``: the rows whose formula is applied to D (one name or a list; all by default for
    ``d`` and ``logit``). The JSON's ``reward_table`` is the path given, or ``None`` for an
    in-memory table.

    Each row's ``thresholds`` (every gamma in (0, 1) where success changes, exact for the
    table's values) are computed by default for a colour-blind table with at most 16 distinct
    rewards; for any other (a learned D) the row says why in ``thresholds_skipped``, and
    ``thresholds=True`` computes them (the CLI's ``--thresholds``; exact and complete, but
    minutes and gigabytes for a learned D on a large task).

    Bad input raises ``ValueError`` with the command line's message (missing, duplicate or
    unknown ids, non-finite values, D outside (0, 1), a bad gamma or row); for an in-memory
    table, ``table[i]`` names the i-th entry given instead of the file's line.
    """
    if rationals not in ("fraction", "str"):
        raise ValueError(f"rationals={rationals!r}: use 'fraction' or 'str'")
    args = dict(
        gamma=_opt_num(gamma), env=[str(env)], reward=_names(reward), variant=_opt_str(variant),
        expert=_opt_str(expert), reward_scale=_opt_num(reward_scale),
        dac_absorbing=_opt_num(dac_absorbing), table_kind=str(kind), thresholds=bool(thresholds),
    )
    if isinstance(table, (str, os.PathLike)):
        data = json.loads(_verify_table(Path(table), args))
    else:
        lines = _table_lines(table)
        with tempfile.TemporaryDirectory(prefix="rewardbias-table-") as d:
            path = Path(d) / "table.csv"
            path.write_text("\n".join(lines) + "\n")
            try:
                text = _verify_table(path, args)
            except ValueError as e:
                raise ValueError(_entry_message(str(e), str(path))) from None
        data = json.loads(text)
        data["reward_table"] = None
    return _rationals(data) if rationals == "fraction" else data


def _verify_table(path: Path, a: dict) -> str:
    return _core.verify_json(reward_table=os.fspath(path), **a)


def _entry_message(msg: str, path: str) -> str:
    """The command line's message about a temporary table file, with ``table[i]`` (the i-th
    entry given) for the file's line ``i + 1`` and ``table`` for the file."""
    def entry(line: str) -> str:
        return f"table[{int(line) - 1}]"

    head, sep, rest = msg.partition(path + ":")
    if not head and sep:
        line, colon, tail = rest.partition(":")
        if colon and line.isdigit():
            tail = re.sub(r"first on line (\d+)", lambda m: f"first at {entry(m[1])}", tail)
            return entry(line) + ":" + tail
    return msg.replace(path, "table")


def predict(
    env: str | Iterable[str] | None = None,
    reward: str | Iterable[str] | None = None,
    gamma: str | int | float | Fraction | None = None,
    variant: str | None = None,
    cls: str = "both",
    steps: int | None = None,
    scenario: str | os.PathLike | None = None,
    mdp: Any = None,
) -> dict[str, Any]:
    """GAIL's game played exactly on each task's MDP, exactly as ``rewardbias predict
    --format json`` with the same flags (``cls`` is ``--class``: ``tabular``, ``linear`` or
    ``both``; budgets from ``scenario``, the built-in table1 by default, or ``steps`` game
    steps for every env). Returns the JSON object as Python data (``json.loads`` of the
    command's output). Bad input raises ``ValueError`` with the command line's message.

    ``mdp``: your own deterministic finite MDP instead of the tasks (``predict --mdp``,
    docs/predict.md): a file path or a ``rewardbias.MDP``; needs ``steps``; the linear class
    needs the MDP's per-state observations (else pass ``cls="tabular"``).
    """
    args = (
        _names(env),
        _names(reward),
        None if gamma is None else _num(gamma),
        variant,
        cls,
        steps,
        None if scenario is None else str(scenario),
    )
    if mdp is None:
        return json.loads(_core.predict_json(*args))
    if isinstance(mdp, (str, os.PathLike)):
        return json.loads(_core.predict_json(*args, os.fspath(mdp)))
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, f"{getattr(mdp, 'name', 'mdp')}.json".replace("/", "_"))
        mdp.write(path)
        return json.loads(_core.predict_json(*args, path))
