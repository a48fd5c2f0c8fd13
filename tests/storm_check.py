#!/usr/bin/env python3
"""Independent check of rewardbias's exact values with the Storm model checker.

Not part of `cargo test` (Storm is optional). Usage, from the repository root:

    python3 -m venv .venv && .venv/bin/pip install stormpy==2.0.0
    cargo build --release
    .venv/bin/python tests/storm_check.py [ENV ...]     # default: all five tasks

For each task it exports the MDP (`rewardbias export`, one reward model per oracle row),
turns the discount into a stopping probability (successors get gamma * P, and 1 - gamma goes
to a new absorbing `stop` state: shared/spec/storm.md), asks Storm for the exact optimum
R{"row"}max=? [ F "stop" ] from the fresh initial state, and compares it, exactly, with
gamma times rewardbias's `initial_value_exact` from `verify --format json`.
Exit code 0 iff every value matches.
"""
import json
import subprocess
import sys
import tempfile
from fractions import Fraction
from pathlib import Path

import stormpy
import stormpy.developer
import stormpy.environments

BIN = Path(__file__).resolve().parent.parent / "target" / "release" / "rewardbias"
GAMMA = Fraction(99, 100)
ENVS = ["empty", "doorkey", "distshift1", "gotodoor", "redbluedoors"]


def stop_form(text: str, gamma: Fraction) -> str:
    """Rewrites a DRN MDP so that total reward until `stop` equals the discounted reward."""
    out, n_states, stop = [], None, None
    lines = text.splitlines()
    for i, line in enumerate(lines):
        if i > 0 and lines[i - 1].strip() == "@nr_states":
            n_states = int(line)
            stop = n_states
            out.append(str(n_states + 1))
            continue
        if i > 0 and lines[i - 1].strip() == "@nr_choices":
            out.append(str(int(line) + 1))
            continue
        s = line.strip()
        if " : " in s and not s.startswith("state") and not s.startswith("action"):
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


def check(env: str) -> bool:
    report = json.loads(subprocess.check_output([str(BIN), "verify", "--env", env, "--format", "json"]))
    ours = {r["reward"].replace("-", "_"): Fraction(r["initial_value_exact"]) for r in report["rows"]}
    with tempfile.TemporaryDirectory() as d:
        drn = Path(d) / f"{env}.drn"
        subprocess.check_call([str(BIN), "export", "--env", env, "-o", str(drn)])
        stop = Path(d) / f"{env}.stop.drn"
        stop.write_text(stop_form(drn.read_text(), GAMMA))
        opts = stormpy.developer.DirectEncodingParserOptions()
        opts.build_choice_labeling = True
        model = stormpy.build_model_from_drn[stormpy.Rational](str(stop), options=opts)
        ok = True
        env_ = stormpy.environments.exact()
        for name, value in sorted(ours.items()):
            prop = stormpy.parse_properties(f'R{{"{name}"}}max=? [ F "stop" ]')[0]
            res = stormpy.model_checking(model, prop, environment=env_)
            got = Fraction(str(res.get_value(model.initial_states[0])))
            want = GAMMA * value
            match = got == want
            ok &= match
            print(f"{env:13s} {name:16s} storm {float(got):.12f} rewardbias {float(want):.12f} {'exact match' if match else 'MISMATCH'}")
        return ok


def main() -> int:
    envs = sys.argv[1:] or ENVS
    results = [check(e) for e in envs]
    return 0 if all(results) else 1


if __name__ == "__main__":
    sys.exit(main())
