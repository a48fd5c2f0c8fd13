"""The numpy-only bring-your-own-discriminator example, round trip through the command line:
`states --pairs` -> examples/byo_discriminator.py -> `verify --reward-table`."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from conftest import REPO, rewardbias_bin

np = pytest.importorskip("numpy")


def cli(*args: str) -> str:
    p = subprocess.run([str(rewardbias_bin()), *args], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    return p.stdout


def test_example_round_trip(tmp_path):
    npz, table = tmp_path / "pairs.npz", tmp_path / "table.jsonl"
    cli("states", "--env", "doorkey", "--pairs", "--format", "npz", "-o", str(npz))
    n = int(cli("states", "--env", "doorkey", "--pairs", "--count"))
    example = REPO / "examples" / "byo_discriminator.py"
    for out in (table, tmp_path / "again.jsonl"):
        p = subprocess.run([sys.executable, str(example), str(npz), str(out)],
                           capture_output=True, text=True)
        assert p.returncode == 0, p.stderr
    # Deterministic, one finite value per pair, ids in order.
    assert table.read_bytes() == (tmp_path / "again.jsonl").read_bytes()
    rows = [json.loads(line) for line in table.read_text().splitlines()]
    assert [r["id"] for r in rows] == list(range(n))
    assert np.all(np.isfinite([r["value"] for r in rows]))
    z = np.load(npz)
    assert z["state"].shape == (n,) and z["image"].shape[1:] == (7, 7, 3)
    report = json.loads(cli("verify", "--env", "doorkey", "--reward-table", str(table),
                            "--table-kind", "logit", "--reward", "neutral",
                            "--reward", "positive", "--format", "json"))
    assert report["discriminator"] == "table" and report["table_kind"] == "logit"
    assert [r["reward"] for r in report["rows"]] == ["neutral", "positive"]
    for r in report["rows"]:
        assert r["guarantee"] == "exact-for-doubles"
        assert 0.0 <= r["success_min"] <= r["success_max"] <= 1.0
        total = sum(r["outcomes"].values())
        assert abs(total - 1.0) < 1e-12
        # A failing optimum comes with its witness.
        assert (r["witness"] is None) == (r["outcomes"]["success"] == 1.0)


def test_python_api_example_runs():
    """examples/byo_python.py: a numpy model of D over pairs() observations, read through
    solve_table(); deterministic output with a row per reward."""
    example = REPO / "examples" / "byo_python.py"
    outs = []
    for _ in range(2):
        p = subprocess.run([sys.executable, str(example), "doorkey", "--steps", "60"],
                           capture_output=True, text=True)
        assert p.returncode == 0, p.stderr
        outs.append(p.stdout)
    assert outs[0] == outs[1]
    lines = outs[0].splitlines()
    assert lines[0].startswith("doorkey: ")
    for row in ("positive", "negative", "neutral"):
        assert any(line.startswith(f"| {row} ") and "exact-for-doubles" in line
                   for line in lines), outs[0]
