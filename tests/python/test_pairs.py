"""`rewardbias.pairs()` against `rewardbias states --pairs`, and `rewardbias.solve_table()`
against `verify()` and the command's `verify --reward-table`."""

from __future__ import annotations

import json
import subprocess
from fractions import Fraction

import numpy as np
import pytest

import rewardbias
from conftest import rewardbias_bin

#: The outcome fields of a verify row (what optimal agents do), compared exactly.
VERDICT = ("success_min", "success_max", "success_exact", "outcomes", "initial_value_exact")


def cli(*args: str) -> str:
    p = subprocess.run([str(rewardbias_bin()), *args], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return p.stdout


@pytest.fixture(scope="module")
def doorkey():
    return rewardbias.pairs("doorkey")


@pytest.mark.parametrize("env,variant", [("empty", "paper"), ("empty", "reference"),
                                         ("distshift1", "paper"), ("redbluedoors", "paper")])
def test_pairs_equal_the_commands_jsonl(env, variant):
    p = rewardbias.pairs(env, variant=variant)
    lines = cli("states", "--env", env, "--variant", variant, "--pairs").splitlines()
    rows = [json.loads(line) for line in lines]
    assert p.n_pairs == len(rows) == 7 * p.n_states
    assert p.id.tolist() == [r["id"] for r in rows] == list(range(len(rows)))
    assert p.state.tolist() == [r["state"] for r in rows]
    assert p.action.tolist() == [r["action"] for r in rows]
    assert p.next.tolist() == [-1 if r["next"] is None else r["next"] for r in rows]
    ends = {None: 0, "success": 1, "failure": 2}
    assert p.end.tolist() == [ends[r["end"]] for r in rows]
    first = rows[::7]
    assert p.initial_p_exact == [r["initial_p"] for r in first]
    assert p.initial_p.tolist() == [float(Fraction(r["initial_p"])) for r in first]
    assert sum(p.initial_fraction(s) for s in range(p.n_states)) == 1
    assert np.array_equal(p.image, np.array([r["obs"]["image"] for r in first], np.uint8))
    assert np.array_equal(p.full_image,
                          np.array([r["obs"]["full_image"] for r in first], np.uint8))
    assert p.direction.tolist() == [r["obs"]["direction"] for r in first]
    assert [p.mission(s) for s in range(p.n_states)] == [r["obs"]["mission"] for r in first]


@pytest.mark.parametrize("env", ["doorkey", "gotodoor"])
def test_pairs_equal_the_commands_npz(env, tmp_path, doorkey):
    p = doorkey if env == "doorkey" else rewardbias.pairs(env)
    npz = tmp_path / "pairs.npz"
    cli("states", "--env", env, "--pairs", "--format", "npz", "-o", str(npz))
    z = np.load(npz)
    for k in ("state", "action", "next", "end", "image", "full_image", "direction",
              "mission_id", "initial_p"):
        assert p[k].dtype == z[k].dtype, k
        assert np.array_equal(p[k], z[k]), k
    assert p.missions == bytes(z["missions"]).decode().split("\n")
    exact = [Fraction(int(a), int(b)) for a, b in zip(z["initial_p_num"], z["initial_p_den"])]
    assert [Fraction(x) for x in p.initial_p_exact] == exact


def test_pairs_arrays_are_consistent(doorkey):
    p = doorkey
    assert p.image.shape == (p.n_states, 7, 7, 3) and p.image.dtype == np.uint8
    assert p.full_image.shape[0] == p.n_states
    ended = p.next == -1
    assert np.array_equal(ended, p.end != 0)
    assert p.next[~ended].max() < p.n_states
    # The expert action is the lowest bit of the shortest-path mask.
    has = p.shortest != 0
    low = np.array([(int(m) & -int(m)).bit_length() - 1 for m in p.shortest])
    assert np.array_equal(p.expert[has], low[has]) and np.all(p.expert[~has] == -1)
    with pytest.raises(ValueError):
        p.image[0, 0, 0, 0] = 1  # read-only


def oracle_values(p, expert, other):
    """One value per pair id: `expert` on the oracle's expert action, `other` elsewhere."""
    on = p.action == p.expert[p.state]
    return np.where(on, expert, other) if isinstance(expert, float) else \
        [expert if x else other for x in on.tolist()]


@pytest.mark.parametrize("env", ["empty", "doorkey", "distshift1", "redbluedoors"])
def test_solve_table_with_the_oracles_rewards_equals_verify(env):
    p = rewardbias.pairs(env)
    rows = ("positive", "negative", "neutral")
    want = rewardbias.verify(gamma="99/100", env=env, reward=list(rows))
    oracle = {"positive": (1, 0), "negative": (0, -1), "neutral": (1, -1)}
    for k, row in enumerate(rows):
        expert, other = oracle[row]
        table = oracle_values(p, Fraction(expert), Fraction(other))
        got = rewardbias.solve_table(env, table, kind="reward", reward=row, gamma="99/100")
        assert set(got) == set(want)
        assert got["discriminator"] == "table" and got["table_kind"] == "reward"
        assert got["reward_table"] is None
        g, w = got["rows"][0], want["rows"][k]
        assert g["reward"] == w["reward"] == row
        assert g["guarantee"] == "exact"
        for f in VERDICT:
            assert g[f] == w[f], (env, row, f)
        assert (g["witness"] is None) == (w["witness"] is None)


@pytest.mark.parametrize("env", ["empty", "doorkey"])
def test_solve_table_with_the_oracles_d_equals_verify_eps(env):
    p = rewardbias.pairs(env)
    rows = ["positive", "neutral", "negative"]
    want = rewardbias.verify(env=env, reward=rows, eps="1/100")
    d = oracle_values(p, 0.99, 0.01)
    h = np.log1p(-0.01) - np.log(0.01)
    for kind, table in (("d", d), ("logit", oracle_values(p, float(h), float(-h)))):
        got = rewardbias.solve_table(env, table, kind=kind, reward=rows)
        for g, w in zip(got["rows"], want["rows"]):
            assert g["guarantee"] == "exact-for-doubles"
            for f in ("success_min", "success_max", "outcomes"):
                assert g[f] == w[f], (env, kind, w["reward"], f)


def test_solve_table_equals_the_commands_reward_table(tmp_path):
    p = rewardbias.pairs("doorkey")
    rng = np.random.default_rng(7)
    d = rng.uniform(0.02, 0.98, p.n_pairs)
    path = tmp_path / "table.jsonl"
    path.write_text("".join(json.dumps({"id": i, "value": float(v)}) + "\n"
                            for i, v in enumerate(d)))
    args = ["verify", "--env", "doorkey", "--reward-table", str(path), "--table-kind", "d",
            "--reward", "neutral", "--reward", "dac", "--format", "json"]
    want = json.loads(cli(*args))
    kw = dict(kind="d", reward=["neutral", "dac"], rationals="str")
    assert rewardbias.solve_table("doorkey", path, **kw) == want
    assert rewardbias.solve_table("doorkey", str(path), **kw) == want
    want["reward_table"] = None
    assert rewardbias.solve_table("doorkey", d, **kw) == want
    # The same table in another shape, and shuffled (ids, values).
    assert rewardbias.solve_table("doorkey", dict(enumerate(d.tolist())), **kw) == want
    perm = rng.permutation(p.n_pairs)
    assert rewardbias.solve_table("doorkey", (perm, d[perm]), **kw) == want


def test_solve_table_thresholds_of_a_large_table_on_request(tmp_path):
    """A table with many distinct values skips its thresholds by default, with the reason;
    ``thresholds=True`` computes them, as the command's ``--thresholds``."""
    p = rewardbias.pairs("empty")
    d = np.random.default_rng(3).uniform(0.05, 0.95, p.n_pairs)
    plain = rewardbias.solve_table("empty", d, kind="d", reward="neutral")["rows"][0]
    assert plain["thresholds"] == [] and plain["blackwell"] is None
    assert "--thresholds" in plain["thresholds_skipped"]
    full = rewardbias.solve_table("empty", d, kind="d", reward="neutral", thresholds=True,
                                  rationals="str")
    path = tmp_path / "table.jsonl"
    path.write_text("".join(json.dumps({"id": i, "value": float(v)}) + "\n"
                            for i, v in enumerate(d)))
    want = json.loads(cli("verify", "--env", "empty", "--reward-table", str(path),
                          "--table-kind", "d", "--reward", "neutral", "--thresholds",
                          "--format", "json"))
    want["reward_table"] = None
    assert full == want
    assert "thresholds_skipped" not in full["rows"][0]
    assert full["rows"][0]["blackwell"] is not None


def error_of(*args, **kw) -> str:
    with pytest.raises(ValueError) as e:
        rewardbias.solve_table(*args, **kw)
    return str(e.value)


def test_solve_table_bad_input_raises_the_commands_messages():
    p = rewardbias.pairs("empty")
    n = p.n_pairs
    good = np.full(n, 0.5)
    short = error_of("empty", good[:-3])
    assert short.startswith("table: field `id`: 3 of 420 pairs have no value"), short
    assert f"first missing: {n - 3}" in short
    long = error_of("empty", np.full(n + 1, 0.5))
    assert long.startswith(f"table[{n}]: field `id`: id {n} does not exist"), long
    dup = error_of("empty", ([0, 1, 1], [0.5, 0.5, 0.5]))
    assert dup.startswith("table[2]: field `id`: id 1 appears twice (first at table[1])"), dup
    bad = good.copy()
    bad[5] = np.nan
    msg = error_of("empty", bad)
    assert msg.startswith("table[5]: field `value`: `nan` is not finite"), msg
    bad[5] = np.inf
    assert "is not finite" in error_of("empty", bad, kind="logit")
    bad[5] = 1.0
    assert "D = 1.0 is outside (0, 1)" in error_of("empty", bad)
    assert "has shape (20, 21)" in error_of("empty", good.reshape(20, 21))
    assert "unknown table kind 'q'" in error_of("empty", good, kind="q")
    assert "add --reward ROW" in error_of("empty", good, kind="reward")
    assert "strictly between 0 and 1" in error_of("empty", good, gamma="1")
    assert "unknown" in error_of("nope", good)
    assert "is not a number" in error_of("empty", ["x"] * n)
    with pytest.raises(ValueError, match="not an integer"):
        rewardbias.solve_table("empty", ([0.5], [0.5]))
    with pytest.raises(ValueError, match="unknown variant|use paper or reference"):
        rewardbias.pairs("empty", variant="nope")
    with pytest.raises(ValueError):
        rewardbias.pairs("nope")


def test_solve_table_missing_file_is_an_os_error(tmp_path):
    with pytest.raises(OSError, match="no-such-table.jsonl"):
        rewardbias.solve_table("empty", tmp_path / "no-such-table.jsonl")
