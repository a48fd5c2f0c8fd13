"""RGB frames against minigrid 3.2.0's renderer, byte for byte: every tile minigrid can draw
for these tasks (each object kind and state, every agent direction, highlight on and off, at
several tile sizes), and whole frames (`render()` with `render_mode="rgb_array"`,
`get_frame` with and without highlight, `agent_pov`) over random seeds and actions on every
task, in both variants; the vector env's frames; RecordVideo; bad input."""

from __future__ import annotations

import os
import warnings

import gymnasium as gym
import numpy as np
import pytest

import rewardbias
from rewardbias import _core

if os.environ.get("REWARDBIAS_REQUIRE_MINIGRID"):
    import minigrid
else:
    minigrid = pytest.importorskip("minigrid", reason="pip install minigrid==3.2.0 (scripts/test-all does)")

from minigrid.core.grid import Grid  # noqa: E402
from minigrid.core.world_object import WorldObj  # noqa: E402

warnings.simplefilter("ignore")

# One code per way an object is drawn (colour only changes the paint), plus every colour once.
SHAPES = [(2, 5, 0), (3, 2, 0), (4, 4, 0), (4, 0, 1), (4, 2, 2), (5, 4, 0), (6, 3, 0), (7, 1, 0),
          (8, 1, 0), (9, 0, 0)]
COLOURS = [(4, c, s) for c in range(6) for s in range(3)] + [(k, c, 0) for k in (2, 3, 5, 6, 7)
                                                              for c in range(6)]


def ref_tile(code, agent_dir, highlight, tile_size):
    obj = None if code is None else WorldObj.decode(*code)
    # The reference's cache is keyed as ours is; clear it so each tile is drawn afresh.
    Grid.tile_cache.clear()
    return Grid.render_tile(obj, agent_dir=agent_dir, highlight=highlight, tile_size=tile_size)


def check_tile(code, agent_dir, highlight, tile_size):
    ref = ref_tile(code, agent_dir, highlight, tile_size)
    # The reference's tile is float64 and truncated when copied into the uint8 frame.
    want = ref.astype(np.uint8)
    got = _core._render_tile(code or (1, 0, 0), agent_dir, highlight, tile_size)
    where = f"tile {code} dir {agent_dir} highlight {highlight} size {tile_size}"
    assert got.shape == want.shape, where
    assert np.array_equal(got, want), f"{where}: {np.argwhere(got != want)[:5].tolist()}"


@pytest.mark.parametrize("tile_size", [1, 2, 3, 5, 8])
def test_every_tile_shape_small_sizes(tile_size):
    for code in [None] + SHAPES:
        for d in (None, 0, 1, 2, 3):
            for hl in (False, True):
                check_tile(code, d, hl, tile_size)


def test_tiles_at_default_size():
    # Each shape, the agent in each direction on an empty cell and on what it can carry
    # (the point of view draws it there), and every colour, at 32.
    for code in [None] + SHAPES:
        check_tile(code, None, False, 32)
    for d in range(4):
        check_tile(None, d, d % 2 == 0, 32)
        check_tile((5, 4, 0), d, True, 32)
    for code in COLOURS:
        check_tile(code, None, True, 8)


def mirror(ref_env, ours):
    """Puts the reference env in our env's state (for variants minigrid does not have)."""
    u, o = ref_env.unwrapped, ours.unwrapped
    s = o.get_state()
    grid, _ = Grid.decode(s["grid"])
    u.grid = grid
    u.width, u.height = o.width, o.height
    u.agent_pos = s["agent_pos"]
    u.agent_dir = s["agent_dir"]
    u.carrying = None if s["carrying"] is None else WorldObj.decode(*s["carrying"])


FRAME_ARGS = [
    dict(),
    dict(highlight=False),
    dict(agent_pov=True),
    dict(highlight=True, tile_size=7),
    dict(highlight=False, tile_size=4, agent_pov=True),
]


def compare_frames(ref, ours, where):
    u, o = ref.unwrapped, ours.unwrapped
    for kw in FRAME_ARGS:
        a, b = u.get_frame(**kw), o.get_frame(**kw)
        assert b.dtype == np.uint8 and a.shape == b.shape, f"{where} {kw}: shape {b.shape}"
        assert np.array_equal(a, b), f"{where} {kw}: {np.argwhere(a != b)[:5].tolist()}"


@pytest.mark.parametrize("task", rewardbias.TASKS)
def test_frames_equal_minigrid(task):
    ref = gym.make(task, render_mode="rgb_array")
    ours = gym.make(rewardbias.env_id(task), render_mode="rgb_array")
    rng = np.random.default_rng(7 + len(task))
    for ep in range(4):
        seed = int(rng.integers(0, 2**31))
        ref.reset(seed=seed)
        ours.reset(seed=seed)
        for t in range(12):
            where = f"{task} seed {seed} step {t}"
            a, b = ref.render(), ours.render()
            assert np.array_equal(a, b), where
            compare_frames(ref, ours, where)
            act = int(rng.choice(7, p=[0.2, 0.2, 0.3, 0.1, 0.05, 0.1, 0.05]))
            r1, r2 = ref.step(act), ours.step(act)
            if r1[2] or r1[3]:
                break


@pytest.mark.parametrize("task", rewardbias.TASKS)
def test_paper_variant_frames_equal_minigrid_on_same_state(task):
    ref = gym.make(task)
    ref.reset(seed=0)
    ours = gym.make(rewardbias.env_id(task, "paper"))
    rng = np.random.default_rng(11)
    for ep in range(3):
        ours.reset(seed=int(rng.integers(0, 2**31)))
        for t in range(8):
            mirror(ref, ours)
            compare_frames(ref, ours, f"{task} paper episode {ep} step {t}")
            _, _, term, trunc, _ = ours.step(int(rng.integers(0, 7)))
            if term or trunc:
                break


def test_frames_while_carrying_and_after_opening():
    # DoorKey: pick up the key (the point of view draws it under the agent), open the door.
    ref = gym.make("MiniGrid-DoorKey-6x6-v0")
    ours = gym.make(rewardbias.env_id("MiniGrid-DoorKey-6x6-v0"))
    ref.reset(seed=0)
    ours.reset(seed=0)
    # seed 0: agent (1,3) facing down, key at (2,3), door at (3,1) (docs/minigrid.md §5).
    for a in [0, 3, 2, 0, 2, 2, 1, 5, 2, 2]:
        ref.step(a)
        ours.step(a)
        compare_frames(ref, ours, f"doorkey action {a}")
    assert ours.unwrapped.carrying is not None
    assert ours.unwrapped.agent_pos == (4, 1)


def test_vector_frames_equal_single_envs_and_sync_vector_env():
    task = "MiniGrid-GoToDoor-6x6-v0"
    n = 4
    ref = gym.vector.SyncVectorEnv([lambda: gym.make(task, render_mode="rgb_array")] * n)
    for threads in (1, 2):
        v = gym.make_vec(rewardbias.env_id(task), num_envs=n, vectorization_mode="vector_entry_point",
                         render_mode="rgb_array", num_threads=threads)
        ref.reset(seed=3)
        v.reset(seed=3)
        rng = np.random.default_rng(5)
        for t in range(15):
            fr, fo = ref.render(), v.render()
            assert isinstance(fo, tuple) and len(fo) == n
            for i in range(n):
                assert np.array_equal(fr[i], fo[i]), f"threads {threads} step {t} env {i}"
            batch = v.unwrapped.get_frames(highlight=False, tile_size=5, agent_pov=t % 2 == 1)
            for i in range(n):
                want = ref.envs[i].unwrapped.get_frame(highlight=False, tile_size=5, agent_pov=t % 2 == 1)
                assert np.array_equal(batch[i], want)
            a = rng.integers(0, 7, n)
            ref.step(a)
            v.step(a)


def test_record_video_writes_a_file(tmp_path):
    if not os.environ.get("REWARDBIAS_REQUIRE_MINIGRID"):
        pytest.importorskip("moviepy", reason="pip install moviepy (scripts/test-all does)")
    from gymnasium.wrappers import RecordVideo

    env = gym.make(rewardbias.env_id("MiniGrid-Empty-Random-6x6-v0"), render_mode="rgb_array")
    env = RecordVideo(env, str(tmp_path), episode_trigger=lambda e: True, disable_logger=True)
    env.reset(seed=1)
    for _ in range(10):
        env.step(1)
    env.close()
    videos = list(tmp_path.glob("*.mp4"))
    assert videos and videos[0].stat().st_size > 1000, videos


def test_rgb_array_list_render_mode():
    env = gym.make(rewardbias.env_id("MiniGrid-DistShift1-v0"), render_mode="rgb_array_list")
    env.reset(seed=0)
    env.step(2)
    frames = env.render()
    assert len(frames) == 2 and frames[0].shape == (7 * 32, 9 * 32, 3)


@pytest.mark.parametrize("mode", ["human", "rgb", "RGB_ARRAY", "depth_array"])
def test_unknown_render_mode_is_refused(mode):
    if mode == "human":
        # gymnasium.make itself wraps an rgb_array env in HumanRendering for "human".
        with pytest.raises(ValueError, match="HumanRendering"):
            rewardbias.MiniGridEnv("MiniGrid-Empty-Random-6x6-v0", render_mode=mode)
    else:
        with pytest.raises(ValueError, match="rgb_array"):
            gym.make(rewardbias.env_id("MiniGrid-Empty-Random-6x6-v0"), render_mode=mode)
    with pytest.raises(ValueError, match="rgb_array"):
        rewardbias.MiniGridVectorEnv("MiniGrid-Empty-Random-6x6-v0", 2, render_mode=mode)


@pytest.mark.parametrize("size", [0, -1, 257, 10**9, 2.5, True, "32"])
def test_bad_tile_size_is_refused(size):
    env = gym.make(rewardbias.env_id("MiniGrid-Empty-Random-6x6-v0")).unwrapped
    env.reset(seed=0)
    with pytest.raises(ValueError, match="1 <= tile_size <= 256"):
        env.get_frame(tile_size=size)
    with pytest.raises(ValueError, match="1 <= tile_size <= 256"):
        rewardbias.MiniGridEnv("MiniGrid-Empty-Random-6x6-v0", render_mode="rgb_array", tile_size=size)
    v = rewardbias.MiniGridVectorEnv("MiniGrid-Empty-Random-6x6-v0", 2)
    with pytest.raises(ValueError, match="1 <= tile_size <= 256"):
        v.get_frames(tile_size=size)
    if isinstance(size, int) and not isinstance(size, bool):
        with pytest.raises(ValueError, match="1 <= tile_size <= 256"):
            _core._render_tile((2, 5, 0), None, False, size)


def test_largest_tile_size_renders():
    env = rewardbias.MiniGridEnv("MiniGrid-Empty-Random-6x6-v0")
    env.reset(seed=0)
    assert env.get_frame(tile_size=256).shape == (6 * 256, 6 * 256, 3)
