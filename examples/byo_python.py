"""Bring your own discriminator, all from Python: fit a small numpy model of D over the
observations of every state-action pair of a task, then solve the task exactly under the
rewards it induces and read what optimal agents do.

Run (after `pip install .`):

    python3 examples/byo_python.py [ENV] [--steps N]

Only numpy is needed besides `rewardbias`. The model is a logistic discriminator per action over
the egocentric image (one-hot object type per view cell) and the direction, fitted by
gradient descent to tell the oracle's expert action from the others, as a GAIL discriminator
trained on expert demonstrations would; replace `fit` with your own network. `pairs()` gives
the observations (`docs/pairs.md`); `solve_table()` is `verify --reward-table` (same code), so
the verdicts are exact for the doubles the model produced.
"""

from __future__ import annotations

import argparse

import numpy as np

import rewardbias

ROWS = ["positive", "negative", "neutral"]


def state_features(p: rewardbias.Pairs) -> np.ndarray:
    """One row per state: one-hot object type per view cell, one-hot direction, a bias."""
    kinds = np.eye(11, dtype=np.float32)[p.image[..., 0]].reshape(p.n_states, -1)
    direction = np.eye(4, dtype=np.float32)[p.direction]
    return np.concatenate([kinds, direction, np.ones((p.n_states, 1), np.float32)], axis=1)


def fit(x: np.ndarray, expert: np.ndarray, steps: int, lr: float = 0.5) -> np.ndarray:
    """Weights `w` (features x 7) of logit(D(s, a)) = x[s] @ w[:, a], fitted by full-batch
    gradient descent on the logistic loss with label 1 on the expert action of each state
    that has one (deterministic: no sampling)."""
    labelled = expert >= 0
    x, expert = x[labelled], expert[labelled]
    y = np.zeros((len(x), 7), np.float32)
    y[np.arange(len(x)), expert] = 1.0
    # Expert pairs are one in seven: weigh them up so both classes count alike.
    weight = np.where(y == 1.0, 6.0, 1.0).astype(np.float32)
    w = np.zeros((x.shape[1], 7), np.float32)
    for _ in range(steps):
        d = 1.0 / (1.0 + np.exp(-(x @ w)))
        w -= lr * x.T @ ((d - y) * weight) / len(x)
    return w


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("env", nargs="?", default="doorkey")
    ap.add_argument("--steps", type=int, default=200, help="gradient steps")
    ap.add_argument("--gamma", default="99/100")
    a = ap.parse_args()

    p = rewardbias.pairs(a.env)
    x = state_features(p)
    w = fit(x, p.expert, a.steps)
    logit = (x @ w).astype(np.float64)  # (states, 7)
    table = logit.reshape(-1)  # pair id = 7 * state + action
    has = p.expert >= 0
    agree = np.mean(np.argmax(logit[has], axis=1) == p.expert[has])
    print(f"{a.env}: {p.n_states} states, {p.n_pairs} pairs; the model's top action is the "
          f"expert's in {agree:.1%} of the states that have one")

    mine = rewardbias.solve_table(a.env, table, kind="logit", reward=ROWS, gamma=a.gamma)
    oracle = rewardbias.verify(env=a.env, reward=ROWS, gamma=a.gamma)
    print(f"gamma {mine['gamma']}: success of optimal agents (min..max over optimal policies)")
    print(f"| {'reward':<9} | {'your D':<15} | {'oracle D':<15} | guarantee |")
    print(f"|{'-' * 11}|{'-' * 17}|{'-' * 17}|{'-' * 11}|")
    for r, o in zip(mine["rows"], oracle["rows"]):
        span = f"{r['success_min']:.4f}..{r['success_max']:.4f}"
        ospan = f"{o['success_min']:.4f}..{o['success_max']:.4f}"
        print(f"| {r['reward']:<9} | {span:<15} | {ospan:<15} | {r['guarantee']} |")
        if r["witness"] is not None:
            wit = r["witness"]
            print(f"|   witness | {' '.join(wit['actions'][:8])} ... ends {wit['end']}")


if __name__ == "__main__":
    main()
