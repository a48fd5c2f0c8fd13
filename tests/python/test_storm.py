"""rewardbias's exact values against the Storm model checker (stormpy 2.0.0), every task.

For every reward model `export` writes (every oracle row, `dac-logit` included) Storm's exact
optimum must equal rewardbias's at the fresh initial state (gamma times `verify`'s
`initial_value_exact`) and at every initial state (`export --values`). stormpy is a test
dependency (scripts/test-all installs it): a missing stormpy fails this module, never skips it.
Needs target/release/rewardbias; does not import the extension.
"""

from __future__ import annotations

import sys
from fractions import Fraction

import pytest

from conftest import REPO, rewardbias_bin

sys.path.insert(0, str(REPO / "tests"))
import storm_check  # noqa: E402  (imports stormpy: an ImportError fails the module)

# The rows with an absorbing state (their terminals pay the absorbing reward per step).
ABSORBING = {"dac", "dac_logit"}


@pytest.fixture(scope="module", params=storm_check.ENVS)
def checked(request) -> storm_check.EnvCheck:
    return storm_check.check(request.param, rewardbias_bin())


def test_export_covers_every_verify_row(checked):
    models = set(checked.drn.models)
    assert models == set(checked.verify_rows), f"{checked.env}: DRN models vs verify rows"
    assert models == set(checked.values), f"{checked.env}: DRN models vs the values file"
    assert {"dac_logit", "dac", "positive", "neutral"} <= models, models
    assert len(models) == 8, models  # every row but fairl (no finite oracle reward)


def test_absorbing_reward_is_in_the_drn(checked):
    for name in checked.drn.models:
        row = checked.verify_rows[name]
        want = Fraction(row["dac_absorbing_reward"]) if name in ABSORBING else Fraction(0)
        assert (row.get("dac_absorbing_reward") is not None) == (name in ABSORBING), name
        assert want != 0 or name not in ABSORBING, f"{name}: an absorbing row paying 0 tests nothing"
        side = checked.values[name]["absorbing"]
        assert (Fraction(side) if side is not None else Fraction(0)) == want, name
        for t in storm_check.TERMINALS:
            assert checked.drn.terminal_rewards[t][name] == want, f"{checked.env} {name} {t}"


def test_values_file_matches_the_drn_and_verify(checked):
    for name, entry in checked.values.items():
        starts = {e["state"]: Fraction(e["probability"]) for e in entry["initial_values_exact"]}
        assert starts == checked.drn.start, f"{checked.env} {name}: initial states differ from the DRN's"
        assert sum(starts.values()) == 1
        weighted = sum(Fraction(e["probability"]) * Fraction(e["value"]) for e in entry["initial_values_exact"])
        assert weighted == Fraction(entry["initial_value_exact"]), name
        assert weighted == Fraction(checked.verify_rows[name]["initial_value_exact"]), name


def test_storm_agrees_exactly_at_every_initial_state(checked):
    for name in checked.drn.models:
        # The fresh initial state and every real one.
        assert checked.compared[name] == 1 + len(checked.drn.start), name
    shown = "; ".join(
        f"{m.model} state {m.state}: storm {m.storm} rewardbias {m.ours}" for m in checked.mismatches[:5]
    )
    assert not checked.mismatches, f"{checked.env}: {len(checked.mismatches)} values differ: {shown}"
