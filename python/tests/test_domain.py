"""Domain maps from Python: the arrays' shapes and meaning, the mirror symmetry of the
sprinter's straight gait, progress only where asked, the GIL released, and Ctrl-C."""

from __future__ import annotations

import _thread
import threading
import time

import numpy as np
import pytest

import slipc

XY = {"x": (-1.0, 1.0), "y": (-0.6, 0.6)}


@pytest.fixture(scope="module")
def small(e1):
    return e1.domain(slice=XY, grid=(9, 7))


def test_arrays_are_shaped_for_imshow(small, e1):
    m = small
    assert m.axes == ("x", "y") and m.extent == (-1.0, 1.0, -0.6, 0.6)
    assert m.in_domain.shape == (7, 9) and m.in_domain.dtype == bool
    for a in (m.distance, m.solutions, m.boundary):
        assert a.shape == (7, 9)
    assert m.controls.shape == (7, 9, e1.horizon, 4)
    assert m.boundary.dtype == np.int8 and m.boundary_classes[0] == "fold"
    np.testing.assert_allclose(m.a, np.linspace(-1, 1, 9))
    np.testing.assert_allclose(m.b, np.linspace(-0.6, 0.6, 7))
    # Row j is the second axis: the point (i, j) of the document is [j, i].
    doc = m.to_dict()
    for p in doc["points"]:
        assert m.solutions[p["j"], p["i"]] == len(p["solutions"])
    assert m.summary["in_domain"] == int(m.in_domain.sum()) > 0
    assert np.array_equal(m.in_domain, m.solutions > 0)
    assert np.all(np.isnan(m.distance[~m.in_domain])) and np.all(np.isfinite(m.distance[m.in_domain]))
    assert np.all(np.isnan(m.controls[~m.in_domain])) and np.all(np.isfinite(m.controls[m.in_domain]))
    # The reference (the slice's centre) is corrected in one step.
    assert m.distance[3, 4] < 1e-8


def test_the_straight_gait_is_mirror_symmetric(e1):
    m = e1.domain(slice={"y": (-0.3, 0.3), "yd": (-0.3, 0.3)}, grid=(11, 11))
    flip = (slice(None, None, -1), slice(None, None, -1))
    # The reference's sheet (the law `slipc solve` continues) mirrors; the far sheets the
    # global search adds are found from starts that are not mirrored.
    inside = m.reference_sheet
    assert 0 < int(inside.sum()) < 121
    assert np.array_equal(inside, inside[flip])
    assert np.all(m.in_domain[inside])
    # The first solution of a point is its sheet-1 one where it has one.
    c, cf = m.controls[inside], m.controls[flip][inside]
    # (y, yd) -> (-y, -yd) mirrors the run: theta, kc, kd the same, phi of opposite sign.
    np.testing.assert_allclose(c[..., [0, 2, 3]], cf[..., [0, 2, 3]], rtol=1e-8, atol=1e-8)
    np.testing.assert_allclose(c[..., 1], -cf[..., 1], rtol=0, atol=1e-8)


def test_thread_count_does_not_change_the_map(e1, small):
    one = e1.domain(slice=XY, grid=(9, 7), threads=1)
    assert one.to_dict() == small.to_dict()


def test_silent_unless_asked(e1, capfd):
    e1.domain(slice=XY, grid=(5, 5))
    out, err = capfd.readouterr()
    assert out == "" and err == ""


def test_progress_callback_and_tqdm_like(e1, capfd):
    seen = []
    m = e1.domain(slice=XY, grid=(9, 7), progress=lambda done, total: seen.append((done, total)))
    assert seen and all(t == 63 for _, t in seen)
    assert [d for d, _ in seen] == sorted(d for d, _ in seen)
    assert seen[-1][0] == m.summary["solutions"]

    class Bar:
        def __init__(self):
            self.n, self.total, self.closed = 0, None, False

        def update(self, k):
            self.n += k

    bar = Bar()
    e1.domain(slice=XY, grid=(9, 7), progress=bar)
    assert bar.total == 63 and bar.n == m.summary["solutions"]
    e1.domain(slice=XY, grid=(5, 5), progress=True)
    _, err = capfd.readouterr()
    assert "solutions" in err


def test_the_gil_is_released_during_a_map(e1):
    ticks = [0]
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks[0] += 1
            time.sleep(0.001)

    t = threading.Thread(target=count)
    t.start()
    start = time.perf_counter()
    e1.domain(slice=XY, grid=(41, 31))
    elapsed = time.perf_counter() - start
    stop.set()
    t.join()
    # The counter ran throughout, at about one tick a millisecond (it would be frozen if the
    # map held the GIL). The map's length is not the point: a faster map must not fail this.
    assert elapsed > 0.02, elapsed
    assert ticks[0] > 0.25 * elapsed / 0.001, (ticks[0], elapsed)


def test_ctrl_c_stops_a_domain_map_within_a_second(e1):
    hit = []

    def interrupt():
        hit.append(time.perf_counter())
        _thread.interrupt_main()

    timer = threading.Timer(0.5, interrupt)
    timer.start()
    start = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        # About half a minute to the end: far longer than the wait for Ctrl-C.
        e1.domain(slice={"x": (-4, 4), "y": (-4, 4)}, grid=(201, 201))
    end = time.perf_counter()
    timer.join()
    assert hit and end - hit[0] < 1.0, end - hit[0]
    assert end - start < 5
    # The package is still usable afterwards.
    assert e1.check().holds
