"""Bad input raises the right Python exception with the command line's message; a Rust panic
never takes the interpreter down."""

from __future__ import annotations

import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest

import rewardbias
from rewardbias import _core

from conftest import rewardbias_bin


def cli_error(*args: str) -> str:
    p = subprocess.run([str(rewardbias_bin()), *args], capture_output=True, text=True)
    assert p.returncode != 0
    return p.stderr.strip().removeprefix("error: ")


def test_unknown_gymnasium_id_is_gymnasiums_error():
    with pytest.raises(gym.error.NameNotFound):
        gym.make("rewardbias/MiniGrid-NoSuchTask-v0")


def test_unknown_env_name_has_the_cli_message():
    with pytest.raises(ValueError) as e:
        rewardbias.MiniGridEnv("no-such-env")
    assert str(e.value).startswith("unknown env 'no-such-env': use one of empty, doorkey")
    with pytest.raises(ValueError) as v:
        rewardbias.verify(env="no-such-env")
    assert str(v.value) == str(e.value)
    assert str(e.value) in cli_error("verify", "--env", "no-such-env")


@pytest.mark.parametrize("action", [7, -1, 100])
def test_invalid_action(action):
    env = gym.make("rewardbias/MiniGrid-Empty-Random-6x6-v0")
    env.reset(seed=0)
    with pytest.raises(rewardbias.InvalidAction, match=rf"invalid action {action}: use an integer in 0..=6"):
        env.step(action)
    # Both the reference's ValueError and Gymnasium's InvalidAction catch it.
    with pytest.raises(ValueError):
        env.step(action)
    with pytest.raises(gym.error.InvalidAction):
        env.step(action)
    # The env is unharmed.
    env.step(2)


def test_invalid_action_in_the_vector_env_steps_no_env():
    venv = gym.make_vec("rewardbias/MiniGrid-Empty-Random-6x6-v0", num_envs=3, vectorization_mode="vector_entry_point")
    obs, _ = venv.reset(seed=0)
    with pytest.raises(rewardbias.InvalidAction, match="invalid action 9"):
        venv.step(np.array([2, 9, 2]))
    with pytest.raises(ValueError, match="got 2 actions for 3 envs"):
        venv.step(np.array([2, 2]))


@pytest.mark.parametrize("gamma", ["1", "0", "1.5", "-0.5", "abc"])
def test_bad_gamma_has_the_cli_message(gamma):
    with pytest.raises(ValueError) as e:
        rewardbias.verify(gamma=gamma, env="empty")
    assert str(e.value) == cli_error("verify", "--gamma", gamma, "--env", "empty")
    assert "--gamma" in str(e.value)


def test_bad_reward_and_variant_have_the_cli_message():
    with pytest.raises(ValueError) as e:
        rewardbias.verify(env="empty", reward="nope")
    assert "nope" in str(e.value)
    with pytest.raises(ValueError, match="unknown variant 'x'"):
        rewardbias.verify(env="empty", variant="x")
    with pytest.raises(ValueError, match="--horizon 'zero'"):
        rewardbias.verify(env="empty", horizon="zero")
    with pytest.raises(ValueError, match="fairl"):
        rewardbias.verify(env="empty", reward="fairl")


def test_seed_out_of_range():
    env = gym.make("rewardbias/MiniGrid-Empty-Random-6x6-v0")
    with pytest.raises(ValueError, match="seed .* too large"):
        env.reset(seed=2**64)
    with pytest.raises(gym.error.Error):
        env.reset(seed=-1)


def test_a_rust_panic_is_a_python_exception_not_a_crash():
    code = (
        "import rewardbias\n"
        "from rewardbias import _core\n"
        "try:\n"
        "    _core._panic_for_test()\n"
        "except BaseException as e:\n"
        "    print(type(e).__name__, e)\n"
        "print('alive')\n"
    )
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "PanicException deliberate panic" in p.stdout
    assert p.stdout.strip().endswith("alive")
