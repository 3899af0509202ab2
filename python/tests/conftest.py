"""Shared fixtures of the Python package's tests.

The tests run against the installed package (`pip install .`, or the wheel .ci/run builds),
never the source tree: with TASL_EXPECT_INSTALLED=1 a test checks that `tasl` was imported
from site-packages. They read the repository's tasks, URDFs and demonstrations (TASL_ROOT,
default: two folders up) and compare with the `tasl` binary where one is found (TASL_BIN,
default: target/release/tasl or target/debug/tasl); those comparisons are skipped without it.
"""

import os
import pathlib
import shutil
import subprocess

import pytest

ROOT = pathlib.Path(os.environ.get("TASL_ROOT", pathlib.Path(__file__).resolve().parents[2]))


def tasl_binary():
    """The `tasl` command line to compare with, or None."""
    given = os.environ.get("TASL_BIN")
    if given:
        return pathlib.Path(given)
    for profile in ("release", "debug"):
        p = ROOT / "target" / profile / "tasl"
        if p.is_file():
            return p
    found = shutil.which("tasl")
    return pathlib.Path(found) if found else None


@pytest.fixture(scope="session")
def root():
    return ROOT


@pytest.fixture(scope="session")
def tasl_bin():
    b = tasl_binary()
    if b is None or not b.is_file():
        pytest.skip("no `tasl` binary to compare with (set TASL_BIN)")
    return b


def run_cli(binary, *args, cwd=ROOT):
    """Runs the command line; returns the completed process."""
    return subprocess.run([str(binary), *map(str, args)], cwd=cwd, capture_output=True, text=True)
