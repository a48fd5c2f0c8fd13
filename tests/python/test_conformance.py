"""The public conformance traces (../shared/conformance/, FORMAT.md) replayed through the
Python env, every recorded field compared: by seed (reset(seed) must reproduce `initial` and
`reset_obs`) and by state, as the Rust `conform` does; the paper-variant traces by state
(their seeds are old-gym seeds, paper/README.md)."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import rewardbias

from conftest import CONFORMANCE, same_reward

FILES = ["empty_random_6x6", "doorkey_6x6", "distshift1", "gotodoor_6x6", "redbluedoors_6x6"]


def episodes(path):
    if not path.exists():
        pytest.fail(f"{path} is missing: the conformance traces live in ../shared/conformance")
    with open(path) as f:
        return [json.loads(line) for line in f if line.strip()]


def check_state(env, rec, where):
    s = env.get_state()
    assert s["grid"].tolist() == rec["grid"], f"{where}: grid"
    assert list(s["agent_pos"]) == rec["agent_pos"], f"{where}: agent_pos"
    assert s["agent_dir"] == rec["agent_dir"], f"{where}: agent_dir"
    carrying = None if s["carrying"] is None else list(s["carrying"])
    assert carrying == rec.get("carrying"), f"{where}: carrying"


def check_obs(obs, rec, mission, where):
    assert obs["image"].tolist() == rec["image"], f"{where}: image"
    assert obs["direction"] == rec["direction"], f"{where}: direction"
    assert obs["mission"] == mission, f"{where}: mission"


def replay(env, ep, obs, paper, where):
    check_obs(obs, ep["reset_obs"], ep["mission"], f"{where} reset")
    last = len(ep["steps"]) - 1
    for t, st in enumerate(ep["steps"]):
        w = f"{where} step {t + 1}"
        obs, reward, term, trunc, info = env.step(st["action"])
        assert same_reward(float(reward), st["reward"]), f"{w}: reward {reward!r} != {st['reward']!r}"
        assert info == {}, w
        if paper:
            # One `done` flag in the fork: terminated is `terminated_without_limit` on the last step.
            expected_term = st["terminated_without_limit"] if t == last else False
            assert term == expected_term, f"{w}: terminated"
        else:
            assert term == st["terminated"], f"{w}: terminated"
        assert trunc == st["truncated"], f"{w}: truncated"
        check_obs(obs, st["obs"], ep["mission"], w)
        check_state(env, st, w)


def from_state(env, ep):
    ini = ep["initial"]
    return env.set_state(
        grid=np.array(ini["grid"]),
        agent_pos=ini["agent_pos"],
        agent_dir=ini["agent_dir"],
        carrying=ini["carrying"],
        target_pos=ep.get("target_pos"),
    )


@pytest.mark.parametrize("name", FILES)
def test_reference_traces(name):
    eps = episodes(CONFORMANCE / f"{name}.jsonl")
    assert len(eps) >= 30
    for ep in eps:
        eid = f"rewardbias/{ep['env']}"
        env = gym.make(eid).unwrapped
        assert (env.width, env.height, env.max_steps) == (ep["width"], ep["height"], ep["max_steps"])
        where = f"{name} seed {ep['seed']} seed replay"
        obs, _ = env.reset(seed=ep["seed"])
        check_state(env, {**ep["initial"], "carrying": None}, f"{where} reset")
        assert env.mission == ep["mission"]
        replay(env, ep, obs, False, where)
        replay(env, ep, from_state(env, ep), False, f"{name} seed {ep['seed']} state replay")


@pytest.mark.parametrize("name", FILES)
def test_paper_traces(name):
    eps = episodes(CONFORMANCE / "paper" / f"{name}.jsonl")
    assert len(eps) >= 20
    for ep in eps:
        eid = rewardbias.env_id(ep["env"], "paper")
        env = gym.make(eid).unwrapped
        assert (env.width, env.height, env.max_steps) == (ep["width"], ep["height"], ep["max_steps"])
        replay(env, ep, from_state(env, ep), True, f"paper {name} seed {ep['seed']} state replay")
