"""Shared fixtures of the pytest suite: the repository's specs, and the `slipc` binary whose
``--json`` output the package must reproduce bit for bit.

The binary is ``$SLIPC_BIN`` (``.ci/run`` sets it to the one ``cargo test --release`` built),
else ``release/slipc`` under ``$CARGO_TARGET_DIR`` or the repository's ``target/``, else
``slipc`` on ``PATH``. Without one the comparisons skip, except under ``CI``, where they fail:
every skip of the suite goes through ``skip_unless_ci`` (or ``importorskip_unless_ci``), so a CI
run (``CI=true``, which ``.ci/run`` sets) cannot pass with a comparison left out.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SPECS = ROOT / "specs"

# A shell starts a background job (`.ci/run &` from a script) with SIGINT ignored, and Python
# then raises no KeyboardInterrupt for it, not even for `_thread.interrupt_main()`: the Ctrl-C
# tests would see calls run to their end. They test what a user's Ctrl-C does, so the suite
# takes Python's own handler whatever the disposition it inherited.
if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


def in_ci() -> bool:
    """Whether this is a CI run: ``CI`` set to ``true``, ``1`` or ``yes``."""
    return os.environ.get("CI", "").strip().lower() in ("true", "1", "yes")


def skip_unless_ci(reason: str, module_level: bool = False):
    """Skip the test (or the whole module, at its top level), or under ``CI`` fail it: a missing
    tool there is a broken CI, not a pass."""
    if in_ci():
        pytest.fail(f"{reason} (CI=true: CI needs it)")
    pytest.skip(reason, allow_module_level=module_level)


def importorskip_unless_ci(module: str):
    """``pytest.importorskip``, failing instead under ``CI``."""
    try:
        return __import__(module)
    except ImportError:
        skip_unless_ci(f"no module {module}", module_level=True)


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
        skip_unless_ci("no slipc binary to compare with (set SLIPC_BIN or build target/release/slipc)")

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
