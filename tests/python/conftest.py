"""Shared helpers of the Python suite (run by scripts/test-all after `pip install .`)."""

from __future__ import annotations

import os
import struct
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[2]
CONFORMANCE = REPO.parent / "shared" / "conformance"


def rewardbias_bin() -> Path:
    """The command-line tool the Python results are compared with (built by cargo)."""
    target = Path(os.environ.get("CARGO_TARGET_DIR", REPO / "target"))
    p = Path(os.environ.get("REWARDBIAS_BIN", target / "release" / "rewardbias"))
    if not p.exists():
        pytest.fail(f"{p} is missing: run `cargo build --release` first (scripts/test-all does)")
    return p


def same_reward(a, b) -> bool:
    """Same Python type and the same IEEE-754 bits."""
    if type(a) is not type(b):
        return False
    if isinstance(a, float):
        return struct.pack("<d", a) == struct.pack("<d", b)
    return a == b


def assert_obs_equal(ours: dict, ref: dict, where: str) -> None:
    assert set(ours) == set(ref), f"{where}: keys {sorted(ours)} != {sorted(ref)}"
    assert isinstance(ours["image"], np.ndarray), where
    assert ours["image"].dtype == ref["image"].dtype, f"{where}: image dtype"
    assert ours["image"].shape == ref["image"].shape, f"{where}: image shape"
    assert np.array_equal(ours["image"], ref["image"]), f"{where}: image differs"
    assert type(ours["direction"]) is type(ref["direction"]) or (
        int(ours["direction"]) == int(ref["direction"])
    ), where
    assert ours["direction"] == ref["direction"], f"{where}: direction"
    assert ours["mission"] == ref["mission"], f"{where}: mission"
