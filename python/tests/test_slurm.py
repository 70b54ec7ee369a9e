"""The Slurm job array run for real (issue 33): ``scripts/slurm/test-local`` starts munged,
slurmctld and slurmd on localhost, runs ``scripts/slurm/slipc-array`` for an E1 domain map (2
array tasks) and the sprinter's synergy search (3), and compares each merged document with one
run's byte for byte. Where Slurm cannot be started (no ``slurm-wlm``/``munge``, not root) the
test is skipped with the script's reason, except under ``CI``, where ``.ci/run`` installs them
and a skip would hide a broken run."""

from __future__ import annotations

import os
import subprocess

from conftest import ROOT, _binary, skip_unless_ci


def test_the_slurm_array_script_merges_to_one_runs_bytes():
    exe = _binary()
    if exe is None or not os.path.exists(exe):
        skip_unless_ci("no slipc binary for the array's tasks (set SLIPC_BIN or build target/release/slipc)")
    p = subprocess.run(
        [str(ROOT / "scripts" / "slurm" / "test-local"), exe], capture_output=True, text=True, timeout=600
    )
    if p.returncode == 77:
        skip_unless_ci(p.stderr.strip().splitlines()[-1])
    assert p.returncode == 0, p.stderr[-4000:]
    assert "domain: the merged map of 2 array tasks equals one run's, byte for byte" in p.stderr
    assert "synergies: the merged search of 3 array tasks equals one run's, byte for byte" in p.stderr
