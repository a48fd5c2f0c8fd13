"""`rewardbias.predict` returns the data `rewardbias predict --format json` prints."""

from __future__ import annotations

import json
import subprocess

import gymnasium as gym
import pytest

import rewardbias

from conftest import rewardbias_bin


def cli_json(*args: str):
    p = subprocess.run([str(rewardbias_bin()), "predict", "--format", "json", *args],
                       capture_output=True, text=True, check=True)
    return json.loads(p.stdout)


def test_predict_equals_the_command_line():
    got = rewardbias.predict(env="empty", reward=["neutral", "dac"], cls="both")
    assert got == cli_json("--env", "empty", "--reward", "neutral", "--reward", "dac")
    assert got["gamma"] == 0.99 and got["variant"] == "paper"
    cells = got["cells"]
    assert [(c["reward"], c["class"]) for c in cells] == [
        ("neutral", "tabular"), ("neutral", "linear"), ("dac", "tabular"), ("dac", "linear")]
    assert all(0.0 <= c["success"] <= 1.0 for c in cells)


def test_predict_steps_and_gamma():
    got = rewardbias.predict(env="distshift1", reward="negative", cls="tabular", steps=3,
                             gamma="0.95")
    assert got == cli_json("--env", "distshift1", "--reward", "negative", "--class", "tabular",
                           "--steps", "3", "--gamma", "0.95")
    assert got["cells"][0]["budget"] == 3


@pytest.mark.parametrize("kwargs, needle", [
    (dict(reward="env-reward"), "no discriminator"),
    (dict(steps=0), "at least 1 game step"),
    (dict(gamma="1.5"), "strictly between 0 and 1"),
    (dict(cls="forest"), "tabular, linear or both"),
])
def test_bad_input_raises_value_error(kwargs, needle):
    with pytest.raises(ValueError, match=needle):
        rewardbias.predict(env="empty", **kwargs)


def test_predict_on_an_mdp_file_and_object_equals_the_command_line(tmp_path):
    path = tmp_path / "empty.json"
    subprocess.run([str(rewardbias_bin()), "states", "--env", "empty", "--pairs", "--format",
                    "mdp", "-o", str(path)], check=True, capture_output=True)
    got = rewardbias.predict(mdp=str(path), reward="neutral", cls="tabular", steps=3)
    assert got == cli_json("--mdp", str(path), "--reward", "neutral", "--class", "tabular",
                           "--steps", "3")
    assert [c["reward"] for c in got["cells"]] == ["neutral"]

    lake = rewardbias.mdp_from_gymnasium(gym.make("FrozenLake-v1", is_slippery=False))
    lake.max_steps = 100  # the game needs the episode's step limit (FrozenLake's TimeLimit)
    lake.write(str(tmp_path / "lake.json"))
    by_object = rewardbias.predict(mdp=lake, reward="neutral", cls="tabular", steps=2)
    by_file = cli_json("--mdp", str(tmp_path / "lake.json"), "--reward", "neutral", "--class",
                       "tabular", "--steps", "2")
    strip = lambda d: [{k: v for k, v in c.items() if k != "env"} for c in d["cells"]]
    assert strip(by_object) == strip(by_file)


def test_predict_linear_on_an_mdp_without_observations_raises(tmp_path):
    lake = rewardbias.mdp_from_gymnasium(gym.make("FrozenLake-v1", is_slippery=False))
    lake.max_steps = 100
    with pytest.raises(ValueError, match="observations"):
        rewardbias.predict(mdp=lake, reward="neutral", cls="linear", steps=2)
