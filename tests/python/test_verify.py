"""`rewardbias.verify` returns the data `rewardbias verify --format json` prints."""

from __future__ import annotations

import json
import subprocess
from fractions import Fraction

import pytest

import rewardbias

from conftest import rewardbias_bin


def cli_json(*args: str):
    p = subprocess.run([str(rewardbias_bin()), "verify", "--format", "json", *args],
                       capture_output=True, text=True, check=True)
    return json.loads(p.stdout)


CASES = [
    (dict(gamma="0.99", env="empty"), ["--gamma", "0.99", "--env", "empty"]),
    (dict(gamma="9/10", env=["doorkey", "distshift1"], reward=["positive", "dac"]),
     ["--gamma", "9/10", "--env", "doorkey", "--env", "distshift1",
      "--reward", "positive", "--reward", "dac"]),
    (dict(gamma="0.99", env="empty", thresholds=True, reward="positive"),
     ["--gamma", "0.99", "--env", "empty", "--thresholds", "--reward", "positive"]),
    (dict(gamma=Fraction(19, 20), env=["empty", "gotodoor"], variant="paper", expert="all",
          reward=["positive", "const-negative"]),
     ["--gamma", "19/20", "--env", "empty", "--env", "gotodoor", "--expert", "all",
      "--reward", "positive", "--reward", "const-negative"]),
    (dict(gamma="0.99", env="empty", eps="1/10", reward=["positive", "fairl", "bounded-neutral"]),
     ["--gamma", "0.99", "--env", "empty", "--eps", "1/10",
      "--reward", "positive", "--reward", "fairl", "--reward", "bounded-neutral"]),
    (dict(gamma="1/2", env="distshift1", variant="reference", reward_scale="2", dac_absorbing="-1/2"),
     ["--gamma", "1/2", "--env", "distshift1", "--variant", "reference", "--reward-scale", "2",
      "--dac-absorbing", "-1/2"]),
    (dict(gamma="0.99", env="doorkey", horizon="episode", reward="negative"),
     ["--gamma", "0.99", "--env", "doorkey", "--horizon", "episode", "--reward", "negative"]),
    (dict(gamma="0.99", env="distshift1", reward=["negative", "neutral"], discriminator="equilibrium"),
     ["--gamma", "0.99", "--env", "distshift1", "--reward", "negative", "--reward", "neutral",
      "--discriminator", "equilibrium"]),
    (dict(gamma="0.99", env="distshift1", reward=["negative", "dac"], discriminator="equilibrium",
          d_off=Fraction(1, 10)),
     ["--gamma", "0.99", "--env", "distshift1", "--reward", "negative", "--reward", "dac",
      "--discriminator", "equilibrium", "--d-off", "1/10"]),
]


@pytest.mark.parametrize("kwargs,args", CASES)
def test_verify_equals_the_cli_json(kwargs, args):
    ours = rewardbias.verify(**kwargs, rationals="str")
    assert ours == cli_json(*args)


def test_exact_rationals_become_fractions():
    raw = rewardbias.verify(gamma="0.99", env="empty", reward=["positive", "dac"], rationals="str")
    exact = rewardbias.verify(gamma="0.99", env="empty", reward=["positive", "dac"])
    assert exact["gamma"] == Fraction(99, 100)
    assert exact["reward_scale"] == 1
    row = exact["rows"][0]
    assert isinstance(row["initial_value_exact"], Fraction)
    assert row["initial_value_exact"] == Fraction(raw["rows"][0]["initial_value_exact"])
    assert abs(float(row["initial_value_exact"]) - row["initial_value"]) < 1e-9
    assert isinstance(row["witness"]["probability"], Fraction)
    assert isinstance(row["witness"]["witness_return_exact"], Fraction)
    dac = exact["rows"][1]
    assert isinstance(dac["dac_absorbing_reward"], Fraction)
    assert dac["dac"]["success_windows"]
    for w in dac["dac"]["success_windows"]:
        for end in ("lo_exact", "hi_exact"):
            assert w[end] is None or isinstance(w[end], Fraction)
    # Nothing else changed.
    assert exact["rows"][0]["label"] == raw["rows"][0]["label"]
    assert exact["variant"] == "paper"


def test_equilibrium_d_off_thresholds_and_errors():
    r = rewardbias.verify(env="distshift1", reward="negative", discriminator="equilibrium")
    (t,) = r["rows"][0]["d_off_thresholds"]
    assert t["closed_form"].startswith("2^(-")
    assert Fraction(t["lo"]) < Fraction(t["hi"])
    at = rewardbias.verify(env="distshift1", reward="negative", discriminator="equilibrium",
                           d_off=Fraction(t["lo"]) / 2)
    assert at["d_off"] == Fraction(t["lo"]) / 2
    assert at["rows"][0]["success_min"] == t["success_below"]["min"]
    with pytest.raises(ValueError, match="--d-off"):
        rewardbias.verify(env="empty", discriminator="equilibrium", d_off="0.5")
    with pytest.raises(ValueError, match="--discriminator equilibrium"):
        rewardbias.verify(env="empty", d_off="0.1")
