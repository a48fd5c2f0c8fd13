"""`rewardbias.phase` returns what `rewardbias phase --format json` prints, with arrays."""

from __future__ import annotations

import json
import subprocess
from fractions import Fraction

import numpy as np
import pytest

import rewardbias

from conftest import rewardbias_bin


def test_same_document_as_the_command_line():
    args = ["--env", "distshift1", "--gammas", "1/2,9/10", "--thetas", "8", "--directions", "1:0,1:-1"]
    p = subprocess.run([str(rewardbias_bin()), "phase", "--format", "json", *args],
                       capture_output=True, text=True, check=True)
    r = rewardbias.phase(env="distshift1", gammas=[Fraction(1, 2), Fraction(9, 10)], thetas=8,
                         directions=[(1, 0), (1, -1)])
    assert r["json"] == json.loads(p.stdout)
    assert r["gammas"].tolist() == [0.5, 0.9]
    assert len(r["tasks"]) == 2
    t = r["tasks"][0]
    assert t["success_min"].shape == (2, len(r["thetas"]))
    assert np.all(t["success_min"] <= t["success_max"])
    # The positive row's direction 1:0 loops at 9/10 (its threshold is 0.618).
    k = r["directions"].index((1, 0))
    assert t["success_max"][1, k] == 0.0
    for line in t["breakpoints"]:
        for p_, q_, before, after in line:
            assert isinstance(p_, int) and isinstance(before[0], Fraction)
            assert before[0] <= before[1] and after[0] <= after[1]
    for b in t["boundaries"]:
        assert b["checked"] and all(isinstance(c, int) for c in b["ray"]["p"])


def test_bad_input_raises_value_error():
    with pytest.raises(ValueError, match="--gammas"):
        rewardbias.phase(env="empty", gammas="0.9,0.5")
    with pytest.raises(ValueError, match="--absorbing"):
        rewardbias.phase(env="empty", absorbing=(1, 0))
