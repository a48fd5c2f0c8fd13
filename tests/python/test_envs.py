"""Registration, spaces, Gymnasium's env checker, rendering and the state interface."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rewardbias


def test_every_task_is_registered_in_both_variants():
    assert len(rewardbias.TASKS) == 5
    assert len(rewardbias.ENV_IDS) == 10
    for eid in rewardbias.ENV_IDS:
        assert eid in gym.registry, eid
    assert "rewardbias/MiniGrid-DoorKey-6x6-v0" in rewardbias.ENV_IDS
    assert "rewardbias/MiniGrid-DoorKey-6x6-paper-v0" in rewardbias.ENV_IDS


@pytest.mark.parametrize("eid", rewardbias.ENV_IDS)
@pytest.mark.parametrize("fully_observed", [False, True])
def test_check_env(eid, fully_observed):
    env = gym.make(eid, fully_observed=fully_observed, render_mode="ansi")
    check_env(env.unwrapped, skip_render_check=False)
    env.close()


@pytest.mark.parametrize("eid", rewardbias.ENV_IDS)
def test_observations_are_in_the_space(eid):
    env = gym.make(eid)
    obs, info = env.reset(seed=3)
    assert info == {}
    assert env.observation_space.contains(obs)
    rng = np.random.default_rng(0)
    for _ in range(300):
        obs, r, term, trunc, info = env.step(int(rng.integers(0, 7)))
        assert env.observation_space.contains(obs)
        assert info == {}
        if term or trunc:
            obs, _ = env.reset()


def test_full_observation_shape_is_the_grid():
    env = gym.make("rewardbias/MiniGrid-RedBlueDoors-6x6-v0", fully_observed=True)
    obs, _ = env.reset(seed=0)
    assert obs["image"].shape == (12, 6, 3)
    x, y = env.unwrapped.agent_pos
    assert list(obs["image"][x][y]) == [10, 0, env.unwrapped.agent_dir]


def test_render_ansi_and_no_render_mode():
    env = gym.make("rewardbias/MiniGrid-DoorKey-6x6-v0", render_mode="ansi")
    env.reset(seed=1)
    text = env.render()
    assert isinstance(text, str) and len(text.splitlines()) == 6
    assert text == env.unwrapped.pprint_grid()
    # rgb_array is supported (test_frames.py); a mode that does not exist is refused.
    with pytest.raises(ValueError, match="render_mode"):
        gym.make("rewardbias/MiniGrid-DoorKey-6x6-v0", render_mode="rgb")


@pytest.mark.parametrize("eid", rewardbias.ENV_IDS)
def test_set_state_of_get_state_continues_identically(eid):
    env = gym.make(eid).unwrapped
    copy = gym.make(eid).unwrapped
    env.reset(seed=11)
    rng = np.random.default_rng(1)
    for t in range(40):
        state = env.get_state()
        obs_copy = copy.set_state(**state)
        assert np.array_equal(obs_copy["image"], env.unwrapped._core.observation()["image"])
        a = int(rng.integers(0, 7))
        r1 = env.step(a)
        r2 = copy.step(a)
        assert np.array_equal(r1[0]["image"], r2[0]["image"]) and r1[1:] == r2[1:], t
        if r1[2] or r1[3]:
            env.reset()


def test_set_state_rejects_bad_states_with_the_field_named():
    env = gym.make("rewardbias/MiniGrid-DoorKey-6x6-v0").unwrapped
    env.reset(seed=0)
    s = env.get_state()
    with pytest.raises(ValueError, match=r"grid has shape \[5, 6, 3\]"):
        env.set_state(**{**s, "grid": s["grid"][:5]})
    bad = s["grid"].copy()
    bad[2][2] = [42, 0, 0]
    with pytest.raises(ValueError, match=r"grid\[2\]\[2\] \[42, 0, 0\] is not a valid"):
        env.set_state(**{**s, "grid": bad})
    with pytest.raises(ValueError, match="agent_pos .* outside"):
        env.set_state(**{**s, "agent_pos": (9, 1)})
    with pytest.raises(ValueError, match="cannot stand on"):
        env.set_state(**{**s, "agent_pos": (0, 0)})
    with pytest.raises(ValueError, match="agent_dir 4"):
        env.set_state(**{**s, "agent_dir": 4})
    g = gym.make("rewardbias/MiniGrid-GoToDoor-6x6-v0").unwrapped
    g.reset(seed=0)
    with pytest.raises(ValueError, match="needs target_pos"):
        g.set_state(**{**g.get_state(), "target_pos": None})


def test_a_deep_copy_continues_identically():
    import copy

    env = gym.make("rewardbias/MiniGrid-GoToDoor-6x6-v0").unwrapped
    env.reset(seed=4)
    env.step(2)
    twin = copy.deepcopy(env)
    for _ in range(3):
        env.step(1)
    assert twin.step_count == 1 and env.step_count == 4
    for _ in range(3):
        twin.step(1)
    for ep in range(20):
        a, b = env.reset(), twin.reset()
        assert np.array_equal(a[0]["image"], b[0]["image"]) and a[0]["mission"] == b[0]["mission"], ep


def test_the_python_example_runs():
    import subprocess
    import sys

    from conftest import REPO

    p = subprocess.run([sys.executable, str(REPO / "examples" / "python_quickstart.py")],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert "vector env: (1024, 7, 7, 3)" in p.stdout
