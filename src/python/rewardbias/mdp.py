"""Your own finite MDP for ``rewardbias.verify(mdp=...)``, in the file format of
docs/mdp-format.md: from a transition table, from a Gymnasium toy-text env, or by breadth-first
enumeration of a deterministic env. Pure Python (no extension needed to build or write one).

Probabilities are exact: a float probability ``p`` is read as
``Fraction(p).limit_denominator(10**6)`` (1/3 stored as 0.333... reads as 1/3), and every
state-action's probabilities must then sum to exactly 1, else ``ValueError``.
"""

from __future__ import annotations

import json
import os
from collections import deque
from fractions import Fraction
from typing import Any, Callable, Hashable, Iterable, Mapping, Sequence

FORMAT = "rewardbias-mdp/1"
_MAX_DEN = 10**6


def _exact(p: Any) -> Fraction:
    if isinstance(p, Fraction):
        return p
    if isinstance(p, (int, str)):
        return Fraction(p)
    return Fraction(float(p)).limit_denominator(_MAX_DEN)


def _fmt(q: Fraction) -> str:
    return str(q.numerator) if q.denominator == 1 else f"{q.numerator}/{q.denominator}"


class MDP:
    """A finite MDP in the file format: ``next[s][a]`` is a state index, ``"success"``,
    ``"failure"`` or a list of ``(target, Fraction)``; ``initial`` a list of
    ``(state, Fraction)``; ``labels`` what a witness shows of each state."""

    def __init__(
        self,
        next: list[list[Any]],
        initial: list[tuple[int, Fraction]],
        name: str = "mdp",
        actions: Sequence[str] | None = None,
        labels: Sequence[Any] | None = None,
        expert: Mapping[str, Any] | None = None,
        observations: Sequence[Any] | None = None,
        max_steps: int | None = None,
    ) -> None:
        self.next = next
        self.initial = initial
        self.name = name
        self.actions = list(actions) if actions is not None else None
        self.labels = list(labels) if labels is not None else None
        self.expert = expert
        self.observations = list(observations) if observations is not None else None
        self.max_steps = max_steps

    @property
    def n_states(self) -> int:
        return len(self.next)

    def is_deterministic(self) -> bool:
        return all(not isinstance(t, list) for row in self.next for t in row)

    def to_json(self) -> str:
        def step(t: Any) -> Any:
            if isinstance(t, list):
                return [[o, _fmt(p)] for o, p in t]
            return t

        obj: dict[str, Any] = {"format": FORMAT, "name": self.name}
        if self.actions is not None:
            obj["actions"] = self.actions
        if self.max_steps is not None:
            obj["max_steps"] = self.max_steps
        obj["initial"] = [[s, _fmt(p)] for s, p in self.initial]
        if self.expert is not None:
            obj["expert"] = self.expert
        if self.labels is not None:
            obj["labels"] = self.labels
        if self.observations is not None:
            obj["observations"] = self.observations
        obj["next"] = [[step(t) for t in row] for row in self.next]
        return json.dumps(obj)

    def write_npz(self, path: str | os.PathLike) -> None:
        """Writes the npz form of the file (docs/mdp-format.md, "npz"): integer arrays
        ``n_actions``, ``n_outcomes``, ``target`` (state, -1 success, -2 failure),
        ``prob_num``/``prob_den``, ``initial_state``/``initial_num``/``initial_den``, and
        ``meta``, the UTF-8 bytes of a JSON object with every other field. Needs numpy."""
        import numpy as np

        code = {"success": -1, "failure": -2}
        n_actions, n_outcomes, target, num, den = [], [], [], [], []
        for row in self.next:
            n_actions.append(len(row))
            for t in row:
                outs = t if isinstance(t, list) else [(t, Fraction(1))]
                n_outcomes.append(len(outs))
                for o, p in outs:
                    q = _exact(p)
                    target.append(code.get(o, o) if isinstance(o, str) else int(o))
                    num.append(q.numerator)
                    den.append(q.denominator)
        meta: dict[str, Any] = {"format": FORMAT, "name": self.name}
        for field in ("actions", "max_steps", "expert", "labels", "observations"):
            if getattr(self, field) is not None:
                meta[field] = getattr(self, field)
        arrays = {
            "meta": np.frombuffer(json.dumps(meta).encode(), dtype=np.uint8),
            "n_actions": np.array(n_actions, dtype=np.int64),
            "n_outcomes": np.array(n_outcomes, dtype=np.int64),
            "target": np.array(target, dtype=np.int64),
            "prob_num": np.array(num, dtype=np.int64),
            "prob_den": np.array(den, dtype=np.int64),
            "initial_state": np.array([s for s, _ in self.initial], dtype=np.int64),
            "initial_num": np.array([_exact(p).numerator for _, p in self.initial], dtype=np.int64),
            "initial_den": np.array(
                [_exact(p).denominator for _, p in self.initial], dtype=np.int64
            ),
        }
        tmp = f"{os.fspath(path)}.tmp.npz"
        np.savez(tmp, **arrays)
        os.replace(tmp, path)

    def write(self, path: str | os.PathLike) -> None:
        """Writes the file (``rewardbias verify --mdp PATH`` reads it): npz when ``path``
        ends in ``.npz`` (:meth:`write_npz`), JSON otherwise."""
        if os.fspath(path).endswith(".npz"):
            return self.write_npz(path)
        tmp = f"{os.fspath(path)}.tmp"
        with open(tmp, "w") as f:
            f.write(self.to_json())
        os.replace(tmp, path)

    def __repr__(self) -> str:
        kind = "deterministic" if self.is_deterministic() else "stochastic"
        return f"<rewardbias.MDP {self.name!r}: {self.n_states} states, {kind}>"


def _reachable(
    starts: Iterable[int], successors: Callable[[int], Iterable[int]]
) -> dict[int, int]:
    """Breadth-first numbering of the states reachable from ``starts``."""
    ids: dict[int, int] = {}
    queue: deque[int] = deque()
    for s in starts:
        if s not in ids:
            ids[s] = len(ids)
            queue.append(s)
    while queue:
        s = queue.popleft()
        for t in successors(s):
            if t not in ids:
                ids[t] = len(ids)
                queue.append(t)
    return ids


def mdp_from_table(
    P: Mapping[int, Mapping[int, Sequence[tuple]]] | Sequence,
    initial: Mapping[int, Any] | Sequence[Any],
    ends: Callable[[int, int, int, float, bool], str | None] | None = None,
    name: str = "mdp",
    actions: Sequence[str] | None = None,
) -> MDP:
    """An MDP from a Gymnasium-style table ``P[s][a] = [(prob, next_state, reward,
    terminated), ...]`` and an initial distribution (a sequence of probabilities per state, or
    a mapping state -> probability).

    ``ends(s, a, next_state, reward, terminated)`` says how a step ends: ``"success"``,
    ``"failure"`` or ``None`` (it continues in ``next_state``). Default: a terminated step is a
    success when its reward is positive, a failure otherwise. Only states reachable from the
    initial distribution are kept (renumbered breadth first; ``labels`` keep the table's
    indices).
    """
    if ends is None:

        def ends(s, a, t, r, term):  # noqa: ANN001
            return ("success" if r > 0 else "failure") if term else None

    if isinstance(initial, Mapping):
        init = {int(s): _exact(p) for s, p in initial.items()}
    else:
        init = {s: _exact(p) for s, p in enumerate(initial)}
    init = {s: p for s, p in init.items() if p != 0}
    total = sum(init.values(), Fraction(0))
    if total != 1:
        raise ValueError(f"initial: the probabilities sum to {total}, not 1: fix them")

    def n_actions(s: int) -> int:
        return len(P[s])

    def outcome(s: int, a: int, entry: tuple) -> tuple[Any, Fraction]:
        prob, t, r, term = entry[0], int(entry[1]), float(entry[2]), bool(entry[3])
        kind = ends(s, a, t, r, term)
        if kind not in (None, "success", "failure"):
            raise ValueError(
                f"ends({s}, {a}, {t}, ...) = {kind!r}: return 'success', 'failure' or None"
            )
        return (kind if kind is not None else t), _exact(prob)

    def successors(s: int) -> Iterable[int]:
        for a in range(n_actions(s)):
            for e in P[s][a]:
                o, p = outcome(s, a, e)
                if isinstance(o, int) and p != 0:
                    yield o

    ids = _reachable(sorted(init), successors)
    order = sorted(ids, key=ids.get)
    nxt: list[list[Any]] = []
    for s in order:
        row = []
        for a in range(n_actions(s)):
            merged: dict[Any, Fraction] = {}
            for e in P[s][a]:
                o, p = outcome(s, a, e)
                if p == 0:
                    continue
                key = ids[o] if isinstance(o, int) else o
                merged[key] = merged.get(key, Fraction(0)) + p
            total = sum(merged.values(), Fraction(0))
            if total != 1:
                raise ValueError(
                    f"P[{s}][{a}]: probabilities sum to {total}, not 1: fix them "
                    f"(floats are read with limit_denominator({_MAX_DEN}))"
                )
            if len(merged) == 1:
                row.append(next(iter(merged)))
            else:
                row.append(sorted(merged.items(), key=lambda kv: (isinstance(kv[0], str), str(kv[0]) if isinstance(kv[0], str) else kv[0])))
        nxt.append(row)
    return MDP(
        nxt,
        [(ids[s], init[s]) for s in sorted(init)],
        name=name,
        actions=actions,
        labels=order,
    )


#: Per toy-text env: which terminated steps are a success (documented in docs/mdp-format.md).
_TOY_ENDS: dict[str, Callable[[int, int, int, float, bool], str | None]] = {
    # The goal pays 1; a hole ends the episode with 0.
    "FrozenLake": lambda s, a, t, r, term: ("success" if r > 0 else "failure") if term else None,
    # The only terminal is the goal (reward -1 like every step); the cliff sends the agent
    # back to the start without ending the episode.
    "CliffWalking": lambda s, a, t, r, term: "success" if term else None,
    # The only terminal is a correct drop-off (+20).
    "Taxi": lambda s, a, t, r, term: ("success" if r > 0 else "failure") if term else None,
}

_TOY_ACTIONS = {
    "FrozenLake": ["left", "down", "right", "up"],
    "CliffWalking": ["up", "right", "down", "left"],
    "Taxi": ["south", "north", "east", "west", "pickup", "dropoff"],
}


def mdp_from_gymnasium(env: Any, name: str | None = None) -> MDP:
    """The exact MDP of a Gymnasium toy-text env (FrozenLake, CliffWalking, Taxi) from its
    ``unwrapped.P`` table and initial distribution (``initial_state_distrib``). Which terminal
    is a success per env: FrozenLake the goal (holes are failures), CliffWalking the goal (the
    cliff is not a terminal: it resets to the start), Taxi a correct drop-off. The expert is
    ``verify``'s default: the env-optimal policy (shortest paths when deterministic; in a
    slippery FrozenLake the policy maximising the discounted success probability at the run's
    gamma).
    """
    u = env.unwrapped
    kind = type(u).__name__.replace("Env", "")
    if kind not in _TOY_ENDS:
        raise ValueError(
            f"{type(u).__name__}: mdp_from_gymnasium knows FrozenLake, CliffWalking and Taxi; "
            "use mdp_from_table(P, initial, ends) for another table"
        )
    spec_id = getattr(getattr(env, "spec", None), "id", None) or kind
    if kind == "FrozenLake":
        slippery = getattr(u, "is_slippery", None)
        if slippery is None:
            # gymnasium keeps it only in the spec's kwargs
            slippery = (getattr(env, "spec", None) and env.spec.kwargs.get("is_slippery", True))
        spec_id = f"{spec_id} {u.nrow}x{u.ncol}{' slippery' if slippery else ''}"
    initial = list(u.initial_state_distrib)
    return mdp_from_table(
        u.P, initial, ends=_TOY_ENDS[kind], name=name or spec_id, actions=_TOY_ACTIONS[kind]
    )


def mdp_from_env(
    env: Any,
    key: Callable[[Any], Hashable],
    load: Callable[[Any, Any], None],
    seeds: Iterable[int] = (0,),
    success: Callable[[float, bool, bool], bool] | None = None,
    name: str | None = None,
    max_states: int = 1_000_000,
) -> MDP:
    """Breadth-first enumeration of a deterministic env from its reset states.

    ``key(env)`` returns a hashable state key of the env's current state (it must determine
    the future: e.g. the agent's pose, the grid, what it carries); ``load(env, k)`` puts the
    env back into the state of key ``k``. The reset states of ``seeds`` are equally likely.
    A step that terminates is a success when ``success(reward, terminated, truncated)`` (default:
    a positive reward), a failure otherwise; truncation is ignored (the analysis' own horizon
    decides). Actions are ``range(env.action_space.n)``.
    """
    if success is None:

        def success(r, term, trunc):  # noqa: ANN001
            return r > 0

    starts: list[Hashable] = []
    for seed in seeds:
        env.reset(seed=seed)
        starts.append(key(env))
    n_act = int(env.action_space.n)
    ids: dict[Hashable, int] = {}
    keys: list[Hashable] = []
    queue: deque[Hashable] = deque()
    for k in starts:
        if k not in ids:
            ids[k] = len(keys)
            keys.append(k)
            queue.append(k)
    nxt: list[list[Any]] = []
    while queue:
        k = queue.popleft()
        row: list[Any] = []
        for a in range(n_act):
            load(env, k)
            _, r, term, trunc, _ = env.step(a)
            if term:
                row.append("success" if success(r, term, trunc) else "failure")
                continue
            k2 = key(env)
            if k2 not in ids:
                if len(keys) >= max_states:
                    raise ValueError(
                        f"more than {max_states} states: raise max_states or check that key() "
                        "ignores the step count"
                    )
                ids[k2] = len(keys)
                keys.append(k2)
                queue.append(k2)
            row.append(ids[k2])
        nxt.append(row)
    counts: dict[int, int] = {}
    for k in starts:
        counts[ids[k]] = counts.get(ids[k], 0) + 1
    initial = [(s, Fraction(c, len(starts))) for s, c in sorted(counts.items())]
    spec_id = getattr(getattr(env, "spec", None), "id", None) or "env"
    return MDP(nxt, initial, name=name or spec_id, labels=list(range(len(keys))))
