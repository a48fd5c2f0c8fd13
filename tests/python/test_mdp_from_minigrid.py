"""`rewardbias.mdp_from_env` on the reference minigrid 3.2.0 package, for the five tasks: the MDP
it enumerates from a few reset states is the Rust one (`states --pairs --format mdp`, reference
rules) restricted to the states reachable from those starts, state for state and action for
action (docs/mdp-format.md §5)."""

from __future__ import annotations

import copy
import json
import os
import subprocess

import numpy as np
import pytest

import rewardbias

if os.environ.get("REWARDBIAS_REQUIRE_MINIGRID"):
    # scripts/test-all installs minigrid: there a missing one is a failure, not a skip.
    import minigrid  # noqa: F401
else:
    pytest.importorskip("minigrid", reason="pip install minigrid==3.2.0 (scripts/test-all does)")

import gymnasium as gym  # noqa: E402

from conftest import rewardbias_bin  # noqa: E402

# Everything of a minigrid env's state that its next steps read. Copied together, so that the
# doors RedBlueDoors keeps beside its grid stay the grid's own objects in the copy.
STATE = ("grid", "agent_pos", "agent_dir", "carrying", "mission", "target_pos", "target_color",
         "red_door", "blue_door")


# minigrid's colour indices (COLOR_TO_IDX) and the object types whose colour is free (door, key,
# ball, box): the Rust MDP names colour-equivalent layouts by one representative.
COLORS = ("red", "green", "blue", "purple", "yellow", "grey")
RECOLOURED = (4, 5, 6, 7)


def key_of(direction, pos, grid_bytes, mission):
    return (int(direction), tuple(int(x) for x in pos), grid_bytes, mission)


def canonical_key(u):
    """The key of minigrid env `u`'s state as the Rust MDP names it: free colours renamed in
    order of first appearance, grid row-major and then the carried object (as
    `mdp::reachable::canonical_colors` does), and GoToDoor's mission naming the renamed target."""
    g = u.grid.encode()  # (x, y, channel)
    rename = {}
    for y in range(g.shape[1]):
        for x in range(g.shape[0]):
            if g[x, y, 0] in RECOLOURED:
                c = int(g[x, y, 1])
                g[x, y, 1] = rename.setdefault(c, len(rename))
    if u.carrying is not None:
        rename.setdefault(COLORS.index(u.carrying.color), len(rename))
    mission = u.mission
    target = getattr(u, "target_color", None)
    if target is not None and COLORS.index(target) in rename:
        mission = f"go to the {COLORS[rename[COLORS.index(target)]]} door"
    return key_of(u.agent_dir, u.agent_pos, g.tobytes(), mission)


def rust_mdp(tmp_path, task):
    path = tmp_path / f"{task}.json"
    subprocess.run([str(rewardbias_bin()), "states", "--env", task, "--variant", "reference",
                    "--pairs", "--format", "mdp", "-o", str(path)], check=True,
                   capture_output=True)
    return json.loads(path.read_text())


@pytest.mark.parametrize("task", rewardbias.TASKS)
def test_mdp_from_env_on_minigrid_is_the_rust_mdp(tmp_path, task):
    rust = rust_mdp(tmp_path, task)
    # The labels carry the pose, the encoded grid (x, y, channel, as minigrid's Grid.encode)
    # and the mission: the state's key on both sides (the carried key is the one missing from
    # the grid). The Rust file keeps a copy of a state per component it occurs in, so a key
    # names one or more Rust states, all with the same future.
    rkey = [key_of(lab["agent_dir"], lab["agent_pos"],
                   np.array(lab["grid"], dtype=np.uint8).tobytes(), lab["mission"])
            for lab in rust["labels"]]
    initial_of = {}
    for s, _ in rust["initial"]:
        initial_of.setdefault(rkey[s], s)

    env = gym.make(task)
    u = env.unwrapped
    saved, order = {}, []

    def key(e):
        k = canonical_key(u)
        if k not in saved:
            saved[k] = copy.deepcopy({a: getattr(u, a) for a in STATE if hasattr(u, a)})
            order.append(k)
        return k

    def load(e, k):
        for a, v in copy.deepcopy(saved[k]).items():
            setattr(u, a, v)
        u.step_count = 0

    seeds = range(3)
    mdp = rewardbias.mdp_from_env(env, key=key, load=load, seeds=seeds)
    assert len(order) == len(mdp.next)

    # Walk both MDPs in step from the same starts: every action of every enumerated state
    # leads to the state (same key) or the end the Rust MDP gives.
    pair = {}
    for s, _ in mdp.initial:
        assert order[s] in initial_of, f"{task}: a reset state the Rust MDP cannot start in"
        pair[s] = initial_of[order[s]]
    todo = list(pair)
    while todo:
        s = todo.pop()
        r = pair[s]
        for a, nxt in enumerate(mdp.next[s]):
            want = rust["next"][r][a]
            if isinstance(nxt, str) or isinstance(want, str):
                assert nxt == want, f"{task}: state {r} action {a}: minigrid {nxt}, Rust {want}"
                continue
            assert order[nxt] == rkey[want], f"{task}: state {r} action {a} leads elsewhere"
            if nxt not in pair:
                pair[nxt] = want
                todo.append(nxt)
    # Nothing is missing: every enumerated state was reached in step, and the Rust states
    # reachable from the same starts have as many distinct keys.
    assert len(pair) == len(mdp.next)
    seen = set(pair.values())
    todo = list(seen)
    while todo:
        for nxt in rust["next"][todo.pop()]:
            if isinstance(nxt, int) and nxt not in seen:
                seen.add(nxt)
                todo.append(nxt)
    assert len({rkey[r] for r in seen}) == len(mdp.next)
