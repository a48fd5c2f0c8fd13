"""`rewardbias.phase` returns what `rewardbias phase --format json` prints, with arrays."""

from __future__ import annotations

import json
import subprocess
from fractions import Fraction

import gymnasium as gym
import numpy as np
import pytest

import rewardbias

from conftest import REPO, rewardbias_bin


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


def test_phase_of_an_mdp_object_or_path_is_the_command_line_document(tmp_path):
    env = gym.make("FrozenLake-v1", map_name="4x4", is_slippery=False)
    m = rewardbias.mdp_from_gymnasium(env, name="frozenlake4x4")
    path = tmp_path / "frozenlake4x4.json"
    m.write(str(path))
    args = ["--gammas", "1/2,9/10", "--thetas", "8", "--directions", "1:-1"]
    cli = subprocess.run([str(rewardbias_bin()), "phase", "--mdp", str(path), "--format", "json", *args],
                         capture_output=True, text=True, check=True).stdout
    by_object = rewardbias.phase(mdp=m, gammas=[Fraction(1, 2), Fraction(9, 10)], thetas=8,
                                 directions=[(1, -1)])
    by_path = rewardbias.phase(mdp=path, gammas="1/2,9/10", thetas=8, directions=[(1, -1)])
    assert by_object["json"] == by_path["json"] == json.loads(cli)
    assert [t["env"] for t in by_object["tasks"]] == ["frozenlake4x4", "frozenlake4x4"]
    # Reaching the goal is the optimum for some directions on every gamma line, not for all.
    t = by_object["tasks"][0]
    assert t["success_max"].max() == 1.0 and t["success_min"].min() == 0.0
    assert all(line for line in t["breakpoints"])


def test_phase_of_an_exported_task_is_phase_of_the_task(tmp_path):
    path = tmp_path / "distshift1.json"
    subprocess.run([str(rewardbias_bin()), "states", "--env", "distshift1", "--pairs", "--format", "mdp",
                    "-o", str(path)], check=True)
    a = rewardbias.phase(env="distshift1", gammas="1/2,9/10", thetas=8, absorbing=(1, 1))
    b = rewardbias.phase(mdp=str(path), gammas="1/2,9/10", thetas=8, absorbing=(1, 1))
    assert a["json"] == b["json"]


def test_phase_of_an_mdp_refuses_what_a_file_cannot_have():
    slippery = REPO / "results" / "beyond" / "frozenlake4x4-slippery.json"
    with pytest.raises(ValueError, match="stochastic"):
        rewardbias.phase(mdp=slippery)
    plain = REPO / "results" / "beyond" / "frozenlake4x4.json"
    with pytest.raises(ValueError, match="drop --env"):
        rewardbias.phase(mdp=plain, env="empty")
