"""Your own MDP from Python (docs/mdp-format.md §5): the builders write the file format, and
``verify(mdp=...)`` takes an ``MDP`` object as it takes a file path."""

from __future__ import annotations

import json
import subprocess
from fractions import Fraction

import gymnasium as gym
import pytest

import rewardbias
from conftest import REPO, rewardbias_bin

# The three-state MDP of tests/all/mdpfile.rs as a Gymnasium-style table: state 3 is the
# success terminal, 4 the failure one (terminated steps; the default `ends` reads the reward).
THREE_P = {
    0: {0: [(1.0, 1, 0, False)], 1: [(0.5, 3, 1, True), (0.5, 4, 0, True)]},
    1: {0: [(2 / 3, 3, 1, True), (1 / 3, 0, 0, False)], 1: [(1.0, 2, 0, False)]},
    2: {0: [(1.0, 4, 0, True)], 1: [(1.0, 2, 0, False)]},
}


def test_mdp_from_table_matches_the_hand_computation():
    m = rewardbias.mdp_from_table(THREE_P, [1, 0, 0], name="three", actions=["safe", "risky"])
    assert m.n_states == 3 and not m.is_deterministic()
    r = rewardbias.verify(mdp=m, gamma="9/10", reward="positive")["rows"][0]
    assert r["success_exact"] == 1
    assert r["initial_value_exact"] == Fraction(190, 73)
    r = rewardbias.verify(mdp=m, gamma="1/2", reward="positive")["rows"][0]
    assert r["success_exact"] == Fraction(1, 2)
    assert r["witness"]["actions"] == ["risky"]


def test_mdp_from_table_refuses_probabilities_that_do_not_sum_to_one():
    bad = {0: {0: [(0.5, 1, 1, True)]}}
    with pytest.raises(ValueError, match="sum to 1/2"):
        rewardbias.mdp_from_table(bad, [1])


def test_frozenlake_4x4_is_the_committed_fixture_and_verify_takes_object_or_path(tmp_path):
    env = gym.make("FrozenLake-v1", map_name="4x4", is_slippery=True)
    m = rewardbias.mdp_from_gymnasium(env, name="FrozenLake-v1 map_name=4x4 is_slippery=True")
    fixture = REPO / "tests" / "data" / "frozenlake4x4-slippery.json"
    assert json.loads(m.to_json()) == json.loads(fixture.read_text())
    by_object = rewardbias.verify(mdp=m, rationals="str")
    by_path = rewardbias.verify(mdp=str(fixture), rationals="str")
    assert by_object == by_path
    cli = subprocess.run(
        [str(rewardbias_bin()), "verify", "--mdp", str(fixture), "--format", "json"],
        check=True, capture_output=True, text=True,
    ).stdout
    assert json.loads(cli) == by_path
    assert all("thresholds_skipped" not in r for r in by_path["rows"])


def test_mdp_from_env_enumerates_a_deterministic_env_as_the_table_does():
    env = gym.make("FrozenLake-v1", map_name="8x8", is_slippery=False)
    u = env.unwrapped

    def load(e, k):
        e.unwrapped.s = k

    enumerated = rewardbias.mdp_from_env(env, key=lambda e: int(e.unwrapped.s), load=load)
    table = rewardbias.mdp_from_gymnasium(env)
    assert enumerated.next == table.next and enumerated.initial == table.initial
    a = rewardbias.verify(mdp=enumerated, rationals="str")["rows"]
    b = rewardbias.verify(mdp=table, rationals="str")["rows"]
    strip = lambda rows: [{k: v for k, v in r.items() if k not in ("env", "witness")} for r in rows]
    assert strip(a) == strip(b)
    assert any(r["thresholds"] for r in a)  # deterministic: thresholds in gamma
    del u


def test_verify_mdp_errors_are_value_errors_naming_the_field(tmp_path):
    p = tmp_path / "bad.json"
    p.write_text('{"format": "rewardbias-mdp/1", "initial": [[0, "1/2"]], "next": [["success"]]}')
    with pytest.raises(ValueError, match="initial"):
        rewardbias.verify(mdp=str(p))
    with pytest.raises(ValueError, match="drop env"):
        rewardbias.verify(mdp=str(p), env="empty")


def test_write_npz_gives_the_same_verify_output_as_json(tmp_path):
    env = gym.make("FrozenLake-v1", map_name="4x4", is_slippery=True)
    m = rewardbias.mdp_from_gymnasium(env)
    m.write(tmp_path / "f.json")
    m.write(tmp_path / "f.npz")
    assert (tmp_path / "f.npz").read_bytes()[:2] == b"PK"
    outs = []
    for f in ("f.json", "f.npz"):
        outs.append(
            subprocess.run(
                [str(rewardbias_bin()), "verify", "--mdp", str(tmp_path / f),
                 "--discriminator", "equilibrium", "--format", "json"],
                check=True, capture_output=True, text=True,
            ).stdout
        )
    assert outs[0] == outs[1]


def test_verify_mdp_takes_the_equilibrium_discriminator_as_the_command_line_does():
    fixture = REPO / "tests" / "data" / "frozenlake4x4-slippery.json"
    for extra in ([], ["--d-off", "1/4"]):
        cli = subprocess.run(
            [str(rewardbias_bin()), "verify", "--mdp", str(fixture), "--discriminator", "equilibrium",
             "--reward", "neutral", *extra, "--format", "json"],
            check=True, capture_output=True, text=True,
        ).stdout
        r = rewardbias.verify(mdp=fixture, discriminator="equilibrium", reward="neutral",
                              d_off="1/4" if extra else None, rationals="str")
        assert r == json.loads(cli)
        assert r["rows"][0]["equilibrium"]["d_off"] == ("1/4" if extra else None)
