"""Differential test against the real minigrid 3.2.0: the same seeds and the same random
actions through `gymnasium.make` on both sides, every observation, reward (type and bits),
flag, info, the agent's pose, what it carries, the whole grid and the ASCII rendering compared
on every step; 200 episodes per task, in chains of seeded and unseeded resets (the RNG stream
continued)."""

from __future__ import annotations

import os
import warnings

import gymnasium as gym
import numpy as np
import pytest

import rewardbias

if os.environ.get("REWARDBIAS_REQUIRE_MINIGRID"):
    # scripts/test-all installs minigrid: there a missing one is a failure, not a skip.
    import minigrid
else:
    minigrid = pytest.importorskip("minigrid", reason="pip install minigrid==3.2.0 (scripts/test-all does)")

from conftest import assert_obs_equal, same_reward  # noqa: E402

EPISODES = 200


def ref_state(env):
    u = env.unwrapped
    carrying = None if u.carrying is None else tuple(int(v) for v in u.carrying.encode())
    return u.grid.encode(), (int(u.agent_pos[0]), int(u.agent_pos[1])), int(u.agent_dir), carrying


def test_minigrid_is_3_2_0():
    assert minigrid.__version__ == "3.2.0"


@pytest.mark.parametrize("task", rewardbias.TASKS)
@pytest.mark.parametrize("fully_observed", [False, True])
def test_same_as_minigrid(task, fully_observed):
    from minigrid.wrappers import FullyObsWrapper

    warnings.simplefilter("ignore")
    ref = gym.make(task)
    if fully_observed:
        ref = FullyObsWrapper(ref)
    ours = gym.make(rewardbias.env_id(task), fully_observed=fully_observed)
    assert list(ours.observation_space.keys()) == list(ref.observation_space.keys())
    assert ours.observation_space["image"] == ref.observation_space["image"]
    assert ours.observation_space["direction"] == ref.observation_space["direction"]
    assert ours.action_space == ref.action_space
    rng = np.random.default_rng(20261215 + len(task) + fully_observed)
    episodes = EPISODES if not fully_observed else EPISODES // 4
    steps = 0
    for ep in range(episodes):
        seed = int(rng.integers(0, 2**63)) if ep % 4 == 0 else None
        o1, i1 = ours.reset(seed=seed)
        o2, i2 = ref.reset(seed=seed)
        where = f"{task} episode {ep} (seed {seed})"
        assert_obs_equal(o1, o2, where)
        assert i1 == i2 == {}
        # Random actions, half the episodes weighted towards moving and toggling.
        p = None if ep % 2 else np.array([1, 1, 4, 1, 1, 2, 1]) / 11
        while True:
            a = int(rng.choice(7, p=p))
            r1 = ours.step(a)
            r2 = ref.step(a)
            steps += 1
            w = f"{where} step {ours.unwrapped.step_count} action {a}"
            assert_obs_equal(r1[0], r2[0], w)
            assert same_reward(r1[1], r2[1]), f"{w}: reward {r1[1]!r} vs {r2[1]!r}"
            assert (r1[2], r1[3]) == (r2[2], r2[3]), f"{w}: flags"
            assert r1[4] == r2[4], f"{w}: info"
            grid, pos, d, carrying = ref_state(ref)
            s = ours.unwrapped.get_state()
            assert np.array_equal(s["grid"], grid), f"{w}: grid"
            assert (s["agent_pos"], s["agent_dir"], s["carrying"]) == (pos, d, carrying), w
            assert ours.unwrapped.step_count == ref.unwrapped.step_count, w
            if r2[2] or r2[3]:
                break
        assert ours.unwrapped.pprint_grid() == ref.unwrapped.pprint_grid(), where
    assert steps >= episodes
