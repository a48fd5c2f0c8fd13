"""Bring your own discriminator: score every state-action pair of a task and write a table.

Draft for the wiring phase (the CLI commands below are not wired yet):

    rewardbias states --env doorkey --variant paper --pairs pairs.npz
    python3 examples/byo_discriminator.py pairs.npz table.jsonl
    rewardbias verify --env doorkey --reward-table table.jsonl --table-kind logit --reward neutral

Only numpy is needed. The model is a tiny logistic discriminator over the egocentric image
(one-hot object types), the direction and the action, with fixed random weights: replace
`logit` with your own network's output. The arrays are documented in docs/pairs.md.
"""

import json
import sys

import numpy as np


def features(z):
    """One row per pair: one-hot object type per view cell, one-hot direction and action."""
    image = z["image"]  # (S, 7, 7, 3) uint8, [state][vx][vy][channel]
    state = z["state"]  # (7S,) the pair's state
    action = z["action"]  # (7S,)
    kinds = np.eye(11, dtype=np.float64)[image[..., 0]].reshape(len(image), -1)
    direction = np.eye(4)[z["direction"]]
    per_state = np.concatenate([kinds, direction], axis=1)
    return np.concatenate([per_state[state], np.eye(7)[action]], axis=1)


def logit(x, seed=0):
    rng = np.random.default_rng(seed)
    w = rng.normal(scale=0.3, size=x.shape[1])
    return x @ w


def main(npz_path, out_path):
    z = np.load(npz_path)
    h = logit(features(z))
    with open(out_path, "w") as f:
        for i, v in enumerate(h):
            # repr(float) round-trips, so the tool sees exactly these doubles.
            f.write(json.dumps({"id": i, "value": float(v)}) + "\n")
    missions = bytes(z["missions"]).decode().split("\n")
    print(f"{len(h)} pairs of {len(z['direction'])} states ({missions[0]!r}) -> {out_path}")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit("usage: byo_discriminator.py PAIRS.npz TABLE.jsonl")
    main(sys.argv[1], sys.argv[2])
