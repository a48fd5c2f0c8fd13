"""The native vector env equals Gymnasium's SyncVectorEnv over the single envs (which the
differential test ties to minigrid), in every autoreset mode."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode, SyncVectorEnv

import rewardbias

N = 8
STEPS = 400


def assert_same(a, b, where):
    oa, ra, ta, ua, ia = a
    ob, rb, tb, ub, ib = b
    assert oa["image"].dtype == ob["image"].dtype and np.array_equal(oa["image"], ob["image"]), where
    assert np.array_equal(oa["direction"], ob["direction"]), where
    assert oa["direction"].dtype == ob["direction"].dtype, where
    assert tuple(oa["mission"]) == tuple(ob["mission"]), where
    assert ra.dtype == rb.dtype and np.array_equal(ra, rb), where
    assert np.array_equal(ta, tb) and np.array_equal(ua, ub), where
    assert set(ia) == set(ib), f"{where}: info keys {set(ia)} vs {set(ib)}"
    if "final_obs" in ib:
        assert np.array_equal(ia["_final_obs"], ib["_final_obs"]), where
        for i in np.flatnonzero(ib["_final_obs"]):
            fa, fb = ia["final_obs"][i], ib["final_obs"][i]
            assert np.array_equal(fa["image"], fb["image"]), where
            assert fa["direction"] == fb["direction"] and fa["mission"] == fb["mission"], where


@pytest.mark.parametrize("eid", rewardbias.ENV_IDS)
@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_vector_env_equals_sync_vector_env(eid, mode):
    native = gym.make_vec(eid, num_envs=N, vectorization_mode="vector_entry_point", autoreset_mode=mode)
    assert isinstance(native.unwrapped, rewardbias.MiniGridVectorEnv)
    assert native.metadata["autoreset_mode"] == mode
    sync = SyncVectorEnv([lambda: gym.make(eid) for _ in range(N)], autoreset_mode=mode)
    assert native.single_observation_space["image"] == sync.single_observation_space["image"]
    assert native.action_space == sync.action_space
    a, b = native.reset(seed=7), sync.reset(seed=7)
    assert_same((*[a[0]] * 1, np.zeros(N), np.zeros(N, bool), np.zeros(N, bool), a[1]),
                (*[b[0]] * 1, np.zeros(N), np.zeros(N, bool), np.zeros(N, bool), b[1]), "reset")
    rng = np.random.default_rng(3)
    ends = 0
    for t in range(STEPS):
        acts = rng.integers(0, 7, N)
        ra, rb = native.step(acts), sync.step(acts)
        assert_same(ra, rb, f"{eid} step {t}")
        ends += int(np.sum(rb[2] | rb[3]))
    assert ends > 0, "no episode ended: the autoreset path was not exercised"


def test_disabled_autoreset_with_a_reset_mask():
    eid = "rewardbias/MiniGrid-GoToDoor-6x6-v0"
    mode = AutoresetMode.DISABLED
    native = gym.make_vec(eid, num_envs=N, vectorization_mode="vector_entry_point", autoreset_mode=mode)
    sync = SyncVectorEnv([lambda: gym.make(eid) for _ in range(N)], autoreset_mode=mode)
    native.reset(seed=1)
    sync.reset(seed=1)
    rng = np.random.default_rng(4)
    for t in range(200):
        acts = rng.integers(0, 7, N)
        ra, rb = native.step(acts), sync.step(acts)
        assert_same(ra, rb, f"step {t}")
        done = rb[2] | rb[3]
        if done.any():
            ra = native.reset(options={"reset_mask": done})
            rb = sync.reset(options={"reset_mask": done})
            assert np.array_equal(ra[0]["image"], rb[0]["image"]), t


def test_copy_false_returns_the_envs_own_buffers():
    v = rewardbias.MiniGridVectorEnv("MiniGrid-DoorKey-6x6-v0", num_envs=4, copy=False)
    o1, _ = v.reset(seed=0)
    o2, *_ = v.step(np.full(4, 2))
    assert o1["image"] is o2["image"]
    w = rewardbias.MiniGridVectorEnv("MiniGrid-DoorKey-6x6-v0", num_envs=4)
    p1, _ = w.reset(seed=0)
    p2, *_ = w.step(np.full(4, 2))
    assert p1["image"] is not p2["image"]
    assert np.array_equal(o2["image"], p2["image"])


def test_copied_batches_stay_as_returned():
    """A batch returned with copy=True is the caller's: later steps and resets, with or
    without copy, leave it unchanged, and the results are those of copy=False."""
    core = rewardbias._core.VecEnv("MiniGrid-GoToDoor-6x6-v0", 8)
    ref = rewardbias._core.VecEnv("MiniGrid-GoToDoor-6x6-v0", 8)
    core.reset([0, 1, 2, 3, 4, 5, 6, 7], None, True)
    ref.reset([0, 1, 2, 3, 4, 5, 6, 7], None, False)
    rng = np.random.default_rng(3)
    kept = []
    for k in range(40):
        a = rng.integers(0, 7, 8)
        copy = k % 3 != 2
        if k % 7 == 6:
            mask = [bool(x) for x in rng.integers(0, 2, 8)]
            got, want = core.reset([None] * 8, mask, copy), ref.reset([None] * 8, mask, False)
        else:
            got, want = core.step(a, copy), ref.step(a, False)
        for g, w in zip(got[:6], want[:6]):
            assert np.array_equal(np.asarray(g), np.asarray(w)), k
        if copy:
            kept.append((got, [np.array(x, copy=True) for x in got[:6] if isinstance(x, np.ndarray)]))
    for got, snapshot in kept:
        arrays = [x for x in got[:6] if isinstance(x, np.ndarray)]
        assert all(np.array_equal(x, y) for x, y in zip(arrays, snapshot))
    # The usual loop drops each batch after the next arrives, so the arrays are written again
    # (two batches in turn); the batches kept (every fifth) must still stay as returned.
    kept = []
    got = None
    for k in range(60):
        a = rng.integers(0, 7, 8)
        got, want = core.step(a, True), ref.step(a, False)
        for g, w in zip(got[:6], want[:6]):
            assert np.array_equal(np.asarray(g), np.asarray(w)), k
        if k % 5 == 0:
            kept.append((got, [np.array(x, copy=True) for x in got[:6] if isinstance(x, np.ndarray)]))
    for got, snapshot in kept:
        arrays = [x for x in got[:6] if isinstance(x, np.ndarray)]
        assert all(np.array_equal(x, y) for x, y in zip(arrays, snapshot))


def test_seeds_as_a_list_and_full_observation():
    v = gym.make_vec("rewardbias/MiniGrid-DoorKey-6x6-v0", num_envs=3, vectorization_mode="vector_entry_point",
                     fully_observed=True)
    obs, _ = v.reset(seed=[5, None, 9])
    assert obs["image"].shape == (3, 6, 6, 3)
    single = gym.make("rewardbias/MiniGrid-DoorKey-6x6-v0", fully_observed=True)
    assert np.array_equal(obs["image"][2], single.reset(seed=9)[0]["image"])
    assert np.array_equal(obs["image"][0], single.reset(seed=5)[0]["image"])


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_threads_do_not_change_results(mode):
    n = 37
    one = rewardbias.MiniGridVectorEnv("MiniGrid-RedBlueDoors-6x6-v0", num_envs=n, autoreset_mode=mode)
    two = rewardbias.MiniGridVectorEnv("MiniGrid-RedBlueDoors-6x6-v0", num_envs=n, autoreset_mode=mode,
                                       num_threads=3)
    a, b = one.reset(seed=2), two.reset(seed=2)
    assert np.array_equal(a[0]["image"], b[0]["image"])
    rng = np.random.default_rng(5)
    for t in range(300):
        acts = rng.integers(0, 7, n)
        assert_same(one.step(acts), two.step(acts), f"step {t}")


@pytest.mark.parametrize("task", ["MiniGrid-Empty-Random-6x6-v0", "MiniGrid-DistShift1-v0"])
def test_many_envs_direct_observations_equal_prepared_ones(task):
    """From 768 envs per thread the vector env computes observations without occlusion
    directly (src/pyext/vector.rs); 800 envs on one thread (direct) must equal the same 800
    envs on two threads (400 each: the prepared grid)."""
    n = 800
    one = rewardbias.MiniGridVectorEnv(task, num_envs=n)
    two = rewardbias.MiniGridVectorEnv(task, num_envs=n, num_threads=2)
    a, b = one.reset(seed=11), two.reset(seed=11)
    assert np.array_equal(a[0]["image"], b[0]["image"])
    rng = np.random.default_rng(9)
    for t in range(60):
        acts = rng.integers(0, 7, n)
        assert_same(one.step(acts), two.step(acts), f"{task} step {t}")


def test_missions_when_the_last_batch_was_dropped_or_kept():
    """The vector env updates its mission tuple in place while it holds the only reference
    (src/pyext/vector.rs, refresh_missions): missions must still equal the single envs'
    when each batch is dropped before the next step, and a tuple kept by the caller must
    never change."""
    eid = "rewardbias/MiniGrid-GoToDoor-6x6-v0"
    n = 16
    native = gym.make_vec(eid, num_envs=n, vectorization_mode="vector_entry_point", copy=False)
    sync = SyncVectorEnv([lambda: gym.make(eid) for _ in range(n)])
    native.reset(seed=3)
    sync.reset(seed=3)
    rng = np.random.default_rng(8)
    kept, kept_as_list = None, None
    changed = 0
    for t in range(300):
        acts = rng.integers(0, 7, n)
        missions = list(native.step(acts)[0]["mission"])
        want = list(sync.step(acts)[0]["mission"])
        assert missions == want, f"step {t}"
        if t == 10:
            kept = native.step(np.full(n, 2))[0]["mission"]
            kept_as_list = list(kept)
            sync.step(np.full(n, 2))
        if t > 10:
            changed += missions != kept_as_list
    assert changed > 0, "no mission changed: the update was not exercised"
    assert list(kept) == kept_as_list
