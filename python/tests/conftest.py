"""Shared fixtures of the pytest suite: the repository's specs, and the `slipc` binary whose
``--json`` output the package must reproduce bit for bit.

The binary is ``$SLIPC_BIN`` (``.ci/run`` sets it to the one ``cargo test --release`` built),
else ``release/slipc`` under ``$CARGO_TARGET_DIR`` or the repository's ``target/``, else
``slipc`` on ``PATH``. Without one the comparisons skip, except under ``CI``, where they fail.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SPECS = ROOT / "specs"


def _binary():
    env = os.environ.get("SLIPC_BIN")
    if env:
        return env
    for target in (os.environ.get("CARGO_TARGET_DIR"), str(ROOT / "target")):
        if target and (Path(target) / "release" / "slipc").is_file():
            return str(Path(target) / "release" / "slipc")
    return shutil.which("slipc")


@pytest.fixture(scope="session")
def cli():
    """Run ``slipc ARGS --json``; return (exit status, parsed document)."""
    exe = _binary()
    if exe is None or not Path(exe).exists():
        if os.environ.get("CI"):
            pytest.fail("no slipc binary: set SLIPC_BIN (CI compares the package with the CLI)")
        pytest.skip("no slipc binary to compare with (set SLIPC_BIN or build target/release/slipc)")

    def run(*args: str):
        p = subprocess.run(
            [exe, *args, "--json"], capture_output=True, text=True, cwd=ROOT, env={**os.environ, "NO_COLOR": "1"}
        )
        return p.returncode, json.loads(p.stdout)

    return run


@pytest.fixture(scope="session")
def e1():
    import slipc

    return slipc.load(SPECS / "e1.slip").problem()
