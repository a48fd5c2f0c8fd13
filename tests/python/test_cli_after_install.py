"""The command-line tool survives the wheel's build (issue 28): scripts/test-all builds
`target/release/rewardbias`, then `pip install .` builds the extension with maturin, then this
suite runs; the binary must still be there and run, and be the same version as the package."""

from __future__ import annotations

import subprocess
from importlib import metadata
from pathlib import Path

import rewardbias
from rewardbias import _core

from conftest import REPO, rewardbias_bin


def test_the_binary_runs_after_the_wheel_is_built_and_installed():
    binary = rewardbias_bin()  # fails, naming the path, when it is missing
    p = subprocess.run([str(binary), "--version"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    name, version = p.stdout.split()
    assert name == "rewardbias"
    assert version == metadata.version("rewardbias") == rewardbias.__version__


def test_the_extension_is_its_own_crate_beside_the_binary():
    # pyproject.toml has maturin build the crate src/pyext (`rewardbias-python`) in the
    # checkout's target dir, where it links the library the binary uses: the installed
    # extension is that build's library, and the binary (checked above) still runs.
    built = REPO / "target" / "release" / "librewardbias_python.so"
    assert built.exists(), f"{built} is missing: was the package installed with `pip install .`?"
    assert Path(_core.__file__).read_bytes() == built.read_bytes()
