"""minigrid 3.2.0's own wrappers on our env and on minigrid's, with the same seeds and actions:
equal observation spaces and equal outputs (observations, rewards, flags, infos) on every
task, for every wrapper docs/wrappers.md lists as supported; the table covers every wrapper
of `minigrid.wrappers`; writes to the grid or the state raise a clear error."""

from __future__ import annotations

import inspect
import os
import re
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import rewardbias
from rewardbias.errors import ReadOnlyError

if os.environ.get("REWARDBIAS_REQUIRE_MINIGRID"):
    import minigrid
else:
    minigrid = pytest.importorskip("minigrid", reason="pip install minigrid==3.2.0 (scripts/test-all does)")

import minigrid.core.mission  # noqa: E402
import minigrid.wrappers as W  # noqa: E402

warnings.simplefilter("ignore")
DOC = Path(__file__).resolve().parents[2] / "docs" / "wrappers.md"
GOAL_TASKS = ("MiniGrid-Empty-Random-6x6-v0", "MiniGrid-DoorKey-6x6-v0", "MiniGrid-DistShift1-v0")

# name -> (how to wrap, the tasks it applies to)
WRAPPERS = {
    "ReseedWrapper": (lambda e: W.ReseedWrapper(e, seeds=(3, 5, 8)), rewardbias.TASKS),
    "ActionBonus": (W.ActionBonus, rewardbias.TASKS),
    "PositionBonus": (lambda e: W.PositionBonus(e, scale=0.5), rewardbias.TASKS),
    "ImgObsWrapper": (W.ImgObsWrapper, rewardbias.TASKS),
    "OneHotPartialObsWrapper": (W.OneHotPartialObsWrapper, rewardbias.TASKS),
    "RGBImgObsWrapper": (W.RGBImgObsWrapper, rewardbias.TASKS),
    "RGBImgPartialObsWrapper": (lambda e: W.RGBImgPartialObsWrapper(e, tile_size=5), rewardbias.TASKS),
    "FullyObsWrapper": (W.FullyObsWrapper, rewardbias.TASKS),
    "DictObservationSpaceWrapper": (W.DictObservationSpaceWrapper, rewardbias.TASKS),
    "FlatObsWrapper": (W.FlatObsWrapper, rewardbias.TASKS),
    "ViewSizeWrapper": (lambda e: W.ViewSizeWrapper(e, agent_view_size=5), rewardbias.TASKS),
    "ViewSizeWrapper(9)": (lambda e: W.ViewSizeWrapper(e, agent_view_size=9), rewardbias.TASKS),
    "DirectionObsWrapper": (lambda e: W.DirectionObsWrapper(e, type="angle_atan2"), GOAL_TASKS),
    "DirectionObsWrapper(slope)": (W.DirectionObsWrapper, GOAL_TASKS),
    "SymbolicObsWrapper": (W.SymbolicObsWrapper, rewardbias.TASKS),
    "StochasticActionWrapper": (lambda e: W.StochasticActionWrapper(e, prob=0.5), rewardbias.TASKS),
    "NoDeath": (lambda e: W.NoDeath(e, no_death_types=("lava",), death_cost=-1.0), rewardbias.TASKS),
}


def assert_same(a, b, where):
    if isinstance(a, dict):
        assert isinstance(b, dict) and list(a) == list(b), f"{where}: keys {list(b)} vs {list(a)}"
        for k in a:
            assert_same(a[k], b[k], f"{where}[{k!r}]")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray), f"{where}: {type(b)}"
        assert a.dtype == b.dtype and a.shape == b.shape, f"{where}: {b.dtype}{b.shape} vs {a.dtype}{a.shape}"
        assert np.array_equal(a, b), f"{where}: values differ"
    elif isinstance(a, (list, tuple)):
        assert type(a) is type(b) and len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{where}[{i}]")
    else:
        assert a == b or (a != a and b != b), f"{where}: {b!r} vs {a!r}"
        assert float(a) == float(b) if isinstance(a, (int, float)) else True, where


def assert_same_space(ours, ref, where):
    """Equal spaces, except that our `mission` is a `Text` where minigrid's is its own
    `MissionSpace` (README: minigrid's would need minigrid installed)."""
    if isinstance(ref, gym.spaces.Dict):
        assert isinstance(ours, gym.spaces.Dict) and list(ours) == list(ref), where
        for k in ref:
            if isinstance(ref[k], minigrid.core.mission.MissionSpace):
                assert isinstance(ours[k], gym.spaces.Text), where
            else:
                assert ours[k] == ref[k], f"{where}[{k!r}]: {ours[k]} vs {ref[k]}"
    else:
        assert ours == ref, f"{where}: {ours} vs {ref}"


def test_table_lists_every_wrapper_of_minigrid():
    text = DOC.read_text()
    rows = {m.group(1) for m in re.finditer(r"^\| `(\w+)` \|", text, re.M)}
    classes = {n for n, c in inspect.getmembers(W, inspect.isclass)
               if c.__module__ == W.__name__ and issubclass(c, gym.Wrapper)}
    assert classes <= rows, f"docs/wrappers.md misses {sorted(classes - rows)}"
    supported = {m.group(1) for m in re.finditer(r"^\| `(\w+)` \| supported", text, re.M)}
    tested = {k.split("(")[0] for k in WRAPPERS}
    assert supported <= tested, f"supported but untested: {sorted(supported - tested)}"


@pytest.mark.parametrize("name", sorted(WRAPPERS))
def test_wrapper_same_as_on_minigrid(name):
    wrap, tasks = WRAPPERS[name]
    for task in tasks:
        ref = wrap(gym.make(task))
        ours = wrap(gym.make(rewardbias.env_id(task)))
        assert_same_space(ours.observation_space, ref.observation_space, f"{name} {task}: observation space")
        assert ours.action_space == ref.action_space
        rng = np.random.default_rng(abs(hash((name, task))) % 2**32)
        for ep in range(3):
            seed = int(rng.integers(0, 2**31)) if ep != 1 else None
            where = f"{name} {task} episode {ep}"
            o1, i1 = ref.reset(seed=seed)
            o2, i2 = ours.reset(seed=seed)
            assert_same(o1, o2, f"{where} reset obs")
            assert_same(i1, i2, f"{where} reset info")
            for t in range(25):
                a = int(rng.choice(7, p=[0.2, 0.2, 0.35, 0.08, 0.04, 0.1, 0.03]))
                r1, r2 = ref.step(a), ours.step(a)
                w = f"{where} step {t} action {a}"
                assert_same(r1[0], r2[0], f"{w} obs")
                assert type(r1[1]) is type(r2[1]) and r1[1] == r2[1], f"{w} reward {r2[1]!r} vs {r1[1]!r}"
                assert (r1[2], r1[3]) == (r2[2], r2[3]), f"{w} flags"
                assert_same(r1[4], r2[4], f"{w} info")
                if r1[2] or r1[3]:
                    break


def test_direction_wrapper_needs_a_goal_on_both():
    for task in ("MiniGrid-GoToDoor-6x6-v0", "MiniGrid-RedBlueDoors-6x6-v0"):
        for env in (gym.make(task), gym.make(rewardbias.env_id(task))):
            with pytest.raises(ValueError, match="Goal"):
                W.DirectionObsWrapper(env).reset(seed=0)


def test_views_are_consistent_with_the_state():
    env = gym.make(rewardbias.env_id("MiniGrid-DoorKey-6x6-v0")).unwrapped
    ref = gym.make("MiniGrid-DoorKey-6x6-v0").unwrapped
    env.reset(seed=0)
    ref.reset(seed=0)
    grid = env.grid  # a held view follows the state, as minigrid's grid object does
    for a in [0, 3, 2, 0, 2, 2, 1, 5]:
        env.step(a)
        ref.step(a)
        assert np.array_equal(grid.encode(), ref.grid.encode())
        for i in range(ref.grid.width):
            for j in range(ref.grid.height):
                c, r = grid.get(i, j), ref.grid.get(i, j)
                assert (c is None) == (r is None)
                if r is not None:
                    assert (c.type, c.color, c.encode()) == (r.type, r.color, r.encode())
                    assert type(c).__mro__[2] is type(r)  # a read-only subclass of minigrid's
                    assert c.can_overlap() == r.can_overlap() and c.see_behind() == r.see_behind()
                    if r.type == "door":
                        assert (c.is_open, c.is_locked) == (r.is_open, r.is_locked)
        assert (env.carrying and env.carrying.encode()) == (ref.carrying and ref.carrying.encode())
        assert (env.agent_pos, env.agent_dir, env.step_count) == (tuple(ref.agent_pos), ref.agent_dir, ref.step_count)
        assert np.array_equal(env.front_pos, ref.front_pos) and np.array_equal(env.right_vec, ref.right_vec)
        assert env.mission == ref.mission and env.max_steps == ref.max_steps
        assert (env.width, env.height, env.agent_view_size) == (ref.width, ref.height, ref.agent_view_size)
        for n in (3, 7, 11):
            g1, m1 = env.gen_obs_grid(n)
            g2, m2 = ref.gen_obs_grid(n)
            assert np.array_equal(m1, m2) and np.array_equal(g1.encode(m1), g2.encode(m2)), n
            assert np.array_equal(g1.encode(), g2.encode()), n
    assert env.grid.get(3, 1).is_open and ("yellow", "door") in env.grid


def test_writes_raise_a_clear_error():
    env = gym.make(rewardbias.env_id("MiniGrid-DoorKey-6x6-v0"))
    env.reset(seed=0)
    u = env.unwrapped
    door = u.grid.get(3, 1)
    with pytest.raises(ReadOnlyError, match="set_state"):
        u.grid.set(1, 1, None)
    with pytest.raises(ReadOnlyError, match="set_state"):
        u.grid.wall_rect(0, 0, 6, 6)
    with pytest.raises(ReadOnlyError, match="set_state"):
        door.is_open = True
    with pytest.raises(ReadOnlyError, match="set_state"):
        door.toggle(u, (3, 1))
    for name, value in [("agent_pos", (2, 2)), ("agent_dir", 0), ("grid", None), ("carrying", None),
                        ("step_count", 0), ("mission", "x"), ("max_steps", 5), ("agent_view_size", 5)]:
        with pytest.raises(ReadOnlyError, match="set_state"):
            setattr(u, name, value)
    with pytest.raises(ReadOnlyError):
        u.grid.width = 3
    # The state did not change.
    assert u.grid.get(3, 1).is_locked and u.agent_pos == (1, 3)
    # A wrapper that writes the grid fails the same way.

    class PutBall(gym.Wrapper):
        def reset(self, **kw):
            out = self.env.reset(**kw)
            from minigrid.core.world_object import Ball

            self.unwrapped.grid.set(1, 1, Ball())
            return out

    with pytest.raises(ReadOnlyError, match="read-only view"):
        PutBall(gym.make(rewardbias.env_id("MiniGrid-Empty-Random-6x6-v0"))).reset(seed=0)


def test_rendering_settings_are_writable():
    # minigrid's `highlight`, `tile_size` and `agent_pov` only choose what `render` draws.
    env = gym.make(rewardbias.env_id("MiniGrid-Empty-Random-6x6-v0"), render_mode="rgb_array")
    env.reset(seed=0)
    env.unwrapped.tile_size = 8
    env.unwrapped.agent_pov = True
    assert env.render().shape == (56, 56, 3)


@pytest.mark.parametrize("n", [0, 1, 2, 4, -3, 257, 2.0])
def test_bad_view_size_is_refused(n):
    env = rewardbias.MiniGridEnv("MiniGrid-Empty-Random-6x6-v0")
    env.reset(seed=0)
    with pytest.raises(ValueError, match="odd"):
        env.gen_obs_grid(n) if n != 0 else env._core.gen_obs_grid(0)


def test_a_deep_copy_views_its_own_state():
    import copy

    env = rewardbias.MiniGridEnv("MiniGrid-DoorKey-6x6-v0")
    env.reset(seed=0)
    twin = copy.deepcopy(env)
    for a in [0, 3]:  # the twin picks up the key
        twin.step(a)
    assert twin.carrying is not None and env.carrying is None
    assert twin.grid.get(2, 3) is None and env.grid.get(2, 3).type == "key"
    assert twin.grid is not env.grid
