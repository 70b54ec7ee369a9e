"""Hostile input from Python (issue 28): Ctrl-C during every long call is a
``KeyboardInterrupt`` (never pyo3's ``PanicException``), file errors of ``Problem.fit`` are the
package's typed errors, a fractional grid or too many threads are refused, a huge spec is
refused within seconds, and a many-step Jacobian that overflows is a typed ``DomainError``."""

from __future__ import annotations

import _thread
import subprocess
import threading
import time

import numpy as np
import pytest

import slipc
from conftest import ROOT, SPECS, _binary, skip_unless_ci


def _synthesized(tmp_path, n):
    """``n`` synthetic maneuvers of the E1 family (``slipc fit --synthesize``), as a file."""
    exe = _binary()
    if exe is None:
        skip_unless_ci("no slipc binary to synthesize data with")
    out = tmp_path / f"synth{n}.csv"
    subprocess.run(
        [exe, "fit", str(SPECS / "fit_e1_family.slip"), "--synthesize", str(n), "--out", str(out)],
        check=True,
        cwd=ROOT,
    )
    return out


def _interrupted(call, after=0.3):
    """Run ``call`` with Ctrl-C ``after`` seconds in; the seconds from Ctrl-C to the raise."""
    hit = []

    def interrupt():
        hit.append(time.perf_counter())
        _thread.interrupt_main()

    timer = threading.Timer(after, interrupt)
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            call()
            pytest.fail("the call finished before Ctrl-C: make it longer")
    finally:
        timer.cancel()
        timer.join()
    return time.perf_counter() - hit[0]


E1_FAMILY = SPECS / "fit_e1_family.slip"
CONTROLS = [0.4923, 0.0, 18773.0, 18773.0]


@pytest.mark.parametrize("which", ["reach", "fit", "map_many", "long_map", "synergies"])
def test_ctrl_c_during_a_long_call_raises_keyboard_interrupt(which, tmp_path, e1):
    if which == "reach":
        call = lambda: e1.reach(samples=1_000_000)  # noqa: E731
    elif which == "fit":
        data = _synthesized(tmp_path, 400)
        p = slipc.load(E1_FAMILY).problem()
        call = lambda: p.fit(data, starts=7)  # noqa: E731
    elif which == "map_many":
        n = 200_000
        apexes = np.tile([0.0, 8.2215, 0.0, 0.0, 0.8854], (n, 1))
        controls = np.tile(CONTROLS * 2, (n, 1))
        call = lambda: slipc.map_many(apexes, controls, jacobian=True)  # noqa: E731
    elif which == "long_map":
        call = lambda: slipc.map([0.0, 8.2215, 0.0, 0.0, 0.8854], [CONTROLS] * 400_000, jacobian=False)  # noqa: E731
    else:
        p = slipc.load(SPECS / "synergy_search.slip").problem()
        call = lambda: p.synergies(slice={"x": (-0.2, 0.2), "y": (-0.2, 0.2)}, grid=(41, 41))  # noqa: E731
    late = _interrupted(call)
    assert late < 1.0, f"{which}: Ctrl-C took {late:.2f} s"
    # The package is still usable afterwards.
    assert e1.check().holds


def test_fit_file_errors_are_the_packages_typed_errors(tmp_path):
    p = slipc.load(E1_FAMILY).problem()
    with pytest.raises(slipc.FileError) as info:
        p.fit(tmp_path / "missing.csv")
    assert info.value.code == "io" and "missing.csv" in info.value.message
    with pytest.raises(slipc.FileError):
        p.fit(tmp_path)
    binary = tmp_path / "binary.csv"
    binary.write_bytes(b"x,xd,y,yd,z,theta0\n0,8,0,0,0.9,\xff\xfe\n")
    with pytest.raises(slipc.ObservationsError) as info:
        p.fit(binary)
    assert info.value.code == "data" and "UTF-8" in info.value.message
    good = _synthesized(tmp_path, 3)
    with pytest.raises(slipc.FileError):
        p.fit(good, sigma=tmp_path / "no-sigma.csv")
    with pytest.raises(slipc.ObservationsError):
        p.fit(good, sigma=binary)


@pytest.mark.parametrize("grid", [(5.9, 5), (5, 5.0), ("5", 5), (True, 5), (5,), 5])
def test_a_grid_that_is_not_two_whole_numbers_is_refused(grid, e1):
    with pytest.raises(slipc.UsageError):
        e1.domain(slice={"x": (-0.01, 0.01), "y": (-0.01, 0.01)}, grid=grid)


def test_threads_beyond_the_limit_are_refused_at_once(e1):
    start = time.perf_counter()
    for threads in (0, 257, 100_000):
        with pytest.raises(slipc.UsageError) as info:
            e1.domain(slice={"x": (-0.01, 0.01), "y": (-0.01, 0.01)}, grid=(3, 3), threads=threads)
        assert "256" in info.value.message
    assert time.perf_counter() - start < 2


def test_a_spec_beyond_the_size_limit_is_refused_within_seconds():
    text = "horizon = 2" + "+0" * 50_000_000
    start = time.perf_counter()
    with pytest.raises(slipc.SpecError) as info:
        slipc.loads(text)
    assert info.value.code == "E0107"
    assert len(str(info.value)) < 2000
    assert time.perf_counter() - start < 5


def test_a_many_step_jacobian_that_overflows_is_a_domain_error():
    with pytest.raises(slipc.DomainError) as info:
        slipc.map([0.0, 8.2215, 0.0, 0.0, 0.8854], [CONTROLS] * 5000, jacobian=True)
    assert info.value.code == "domain.non_finite" and info.value.step is not None
    apexes = np.array([[0.0, 8.2215, 0.0, 0.0, 0.8854]])
    with pytest.raises(slipc.DomainError):
        slipc.map_many(apexes, np.array([CONTROLS * 5000]), jacobian=True)
