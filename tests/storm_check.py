#!/usr/bin/env python3
"""Independent check of rewardbias's exact values with the Storm model checker.

The Python suite runs it (tests/python/test_storm.py, through scripts/test-all); it is also a
script. Usage, from the repository root:

    python3 -m venv .venv && .venv/bin/pip install stormpy==2.0.0
    cargo build --release --bin rewardbias
    .venv/bin/python tests/storm_check.py [ENV ...]     # default: all five tasks

For each task it exports the MDP (`rewardbias export --values`: one reward model per oracle
row, and beside the file rewardbias's exact optimal value of every initial DRN state), turns
the discount into a stopping probability (successors get gamma * P, and 1 - gamma goes to a
new absorbing `stop` state: docs/storm.md), asks Storm for the exact optimum
R{"row"}max=? [ F "stop" ] of every state, and compares, exactly (Fraction):
  - Storm's value of every initial state with rewardbias's (the side file);
  - Storm's value of the fresh initial state with gamma times `verify --format json`'s
    `initial_value_exact`, which must also be the side file's weighted sum.
Exit code 0 iff every value matches.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from fractions import Fraction
from pathlib import Path

import stormpy
import stormpy.developer
import stormpy.environments

REPO = Path(__file__).resolve().parent.parent
GAMMA = Fraction(99, 100)
ENVS = ["empty", "doorkey", "distshift1", "gotodoor", "redbluedoors"]
TERMINALS = ("success", "failure", "timeout")


def default_bin() -> Path:
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    return Path(os.environ.get("REWARDBIAS_BIN", target / "release" / "rewardbias"))


def stop_form(text: str, gamma: Fraction) -> str:
    """Rewrites a DRN MDP so that total reward until `stop` equals the discounted reward."""
    out, stop = [], None
    lines = text.splitlines()
    for i, line in enumerate(lines):
        prev = lines[i - 1].strip() if i > 0 else ""
        if prev == "@nr_states":
            stop = int(line)
            out.append(str(stop + 1))
            continue
        if prev == "@nr_choices":
            out.append(str(int(line) + 1))
            continue
        s = line.strip()
        if " : " in s and not s.startswith(("state", "action")):
            tgt, p = s.split(" : ")
            out.append(f"\t\t{tgt} : {Fraction(p) * gamma}")
            # The stop edge goes after the action's last successor.
            nxt = lines[i + 1].strip() if i + 1 < len(lines) else ""
            if " : " not in nxt or nxt.startswith(("state", "action")):
                out.append(f"\t\t{stop} : {1 - gamma}")
            continue
        out.append(line)
    # The stop state: absorbing, zero reward in every model.
    models = text.split("@reward_models\n", 1)[1].split("\n", 1)[0].split()
    zeros = ", ".join("0" for _ in models)
    out.append(f"state {stop} stop")
    out.append(f"\taction stay [{zeros}]")
    out.append(f"\t\t{stop} : 1")
    return "\n".join(out) + "\n"


@dataclass
class Drn:
    """What the checks need from an exported file."""

    models: list[str]
    start: dict[int, Fraction]  # state 0's `start` action: initial state -> probability
    labels: dict[str, int]  # terminal label -> state id
    terminal_rewards: dict[str, dict[str, Fraction]]  # terminal -> model -> per-step reward


def parse_drn(text: str) -> Drn:
    lines = text.splitlines()
    models = lines[lines.index("@reward_models") + 1].split()
    start: dict[int, Fraction] = {}
    labels: dict[str, int] = {}
    terminal_rewards: dict[str, dict[str, Fraction]] = {}
    state, label = None, None
    for line in lines[lines.index("@model") + 1 :]:
        s = line.strip()
        if s.startswith("state "):
            parts = s.split()
            state, label = int(parts[1]), (parts[2] if len(parts) > 2 else None)
            if label in TERMINALS:
                labels[label] = state
        elif s.startswith("action "):
            rewards = s.split("[", 1)[1].rstrip("]").split(",")
            if label in TERMINALS:
                terminal_rewards[label] = {m: Fraction(r.strip()) for m, r in zip(models, rewards)}
        elif " : " in s and state == 0:
            tgt, p = s.split(" : ")
            start[int(tgt)] = Fraction(p)
    return Drn(models, start, labels, terminal_rewards)


@dataclass
class Mismatch:
    model: str
    state: int
    storm: Fraction
    ours: Fraction


@dataclass
class EnvCheck:
    """Everything compared for one task (the pytest module asserts on it)."""

    env: str
    verify_rows: dict[str, dict]  # Storm model name -> verify's JSON row
    drn: Drn
    values: dict[str, dict]  # Storm model name -> the side file's entry
    compared: dict[str, int] = field(default_factory=dict)  # model -> states compared
    mismatches: list[Mismatch] = field(default_factory=list)


def run_bin(binary: Path, *args: str) -> bytes:
    return subprocess.run([str(binary), *args], check=True, capture_output=True).stdout


def check(env: str, binary: Path | None = None, gamma: Fraction = GAMMA) -> EnvCheck:
    """Exports `env`, solves every reward model with Storm exactly, and compares every initial
    state's value and the fresh initial state's with rewardbias's."""
    binary = binary or default_bin()
    g = f"{gamma.numerator}/{gamma.denominator}"
    report = json.loads(run_bin(binary, "verify", "--env", env, "--gamma", g, "--format", "json"))
    if Fraction(report["gamma"]) != gamma:
        raise ValueError(f"verify ran at gamma {report['gamma']}, not {g}")
    verify_rows = {r["reward"].replace("-", "_"): r for r in report["rows"]}
    with tempfile.TemporaryDirectory() as d:
        drn_path, values_path = Path(d) / f"{env}.drn", Path(d) / f"{env}.values.json"
        run_bin(binary, "export", "--env", env, "--gamma", g, "-o", str(drn_path), "--values", str(values_path))
        text = drn_path.read_text()
        side = json.loads(values_path.read_text())
        if Fraction(side["gamma"]) != gamma:
            raise ValueError(f"export wrote values at gamma {side['gamma']}, not {g}")
        out = EnvCheck(env, verify_rows, parse_drn(text), {m["model"]: m for m in side["models"]})
        stop = Path(d) / f"{env}.stop.drn"
        stop.write_text(stop_form(text, gamma))
        opts = stormpy.developer.DirectEncodingParserOptions()
        opts.build_choice_labeling = True
        model = stormpy.build_model_from_drn[stormpy.Rational](str(stop), options=opts)
    # Storm keeps the file's state ids: check it on the labelled states before reading values.
    if list(model.initial_states) != [0]:
        raise ValueError(f"{env}: Storm's initial states are {list(model.initial_states)}, not [0]")
    for name, sid in out.drn.labels.items():
        if list(model.labeling.get_states(name)) != [sid]:
            raise ValueError(f"{env}: Storm's `{name}` state is not DRN state {sid}")
    env_ = stormpy.environments.exact()
    for name in out.drn.models:
        prop = stormpy.parse_properties(f'R{{"{name}"}}max=? [ F "stop" ]')[0]
        res = stormpy.model_checking(model, prop, environment=env_)

        def storm(s: int) -> Fraction:
            return Fraction(str(res.get_value(s)))

        wanted = [(0, gamma * Fraction(verify_rows[name]["initial_value_exact"]))] if name in verify_rows else []
        entry = out.values.get(name, {"initial_values_exact": []})
        wanted += [(e["state"], Fraction(e["value"])) for e in entry["initial_values_exact"]]
        for s, ours in wanted:
            got = storm(s)
            if got != ours:
                out.mismatches.append(Mismatch(name, s, got, ours))
        out.compared[name] = len(wanted)
    return out


def main() -> int:
    ok = True
    for env in sys.argv[1:] or ENVS:
        c = check(env)
        bad = {m.model for m in c.mismatches}
        for name, n in c.compared.items():
            status = "MISMATCH" if name in bad else "exact match"
            print(f"{env:13s} {name:16s} {n:5d} states (fresh start + every initial state) {status}")
        for m in c.mismatches[:10]:
            print(f"  {m.model} state {m.state}: storm {m.storm} rewardbias {m.ours}")
        ok &= not c.mismatches
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
