"""Exact Jacobians (dual numbers) against numpy central differences, entry by entry.

The differences use a finer integrator tolerance (1e-13 m) than the default so that their
own noise (tolerance / step) stays near 1e-9; the bound, 1e-5 of each column's largest entry
plus 1e-7, is far below any real error: a wrong sign, a missing chain-rule factor or a column
of another control gives errors of the entries' own size."""

from __future__ import annotations

import numpy as np
import pytest

import slipc
from conftest import SPECS

TOL = 1e-13


def central(f, x, steps):
    cols = []
    for k, h in enumerate(steps):
        e = np.zeros_like(x)
        e[k] = h
        cols.append((f(x + e) - f(x - e)) / (2 * h))
    return np.stack(cols, axis=-1)


def close(exact, numeric):
    scale = np.max(np.abs(exact), axis=0, keepdims=True)
    assert np.all(np.abs(exact - numeric) <= 1e-5 * scale + 1e-7), np.max(np.abs(exact - numeric))


def control_steps(u):
    # Angles in rad: 1e-5; stiffnesses in N/m: 1e-5 of their value.
    return np.where(np.abs(u) > 10, 1e-5 * np.abs(u), 1e-5)


@pytest.mark.parametrize("spec", [None, "e1.slip", "circle.slip"])
def test_map_jacobians_against_central_differences(e1, spec):
    sol = e1.solve({"y": 0.04, "yd": -0.05})
    x0, u = sol.apexes[0], sol.controls.reshape(-1)
    model = None if spec is None else slipc.load(SPECS / spec).model()
    _, d_apex, d_u = slipc.map(x0, u, model=model, tolerance=TOL)
    f_x = lambda x: slipc.map(x, u, model=model, jacobian=False, tolerance=TOL)
    f_u = lambda v: slipc.map(x0, v, model=model, jacobian=False, tolerance=TOL)
    close(d_apex, central(f_x, x0, [1e-5] * 5))
    close(d_u, central(f_u, u, control_steps(u)))


def test_map_many_jacobians_against_central_differences(e1):
    sol = e1.solve({})
    xs = sol.apexes[0] + np.array([[0, 0, 0, 0, 0], [0.1, -0.05, 0.02, 0.03, 0.002]])
    us = np.tile(sol.controls.reshape(1, -1), (2, 1))
    _, d_apex, d_u = slipc.map_many(xs, us, jacobian=True, tolerance=TOL)
    for k in range(2):
        f_x = lambda x: slipc.map_many(x[None], us[k : k + 1], tolerance=TOL)[0]
        f_u = lambda v: slipc.map_many(xs[k : k + 1], v[None], tolerance=TOL)[0]
        close(d_apex[k], central(f_x, xs[k], [1e-5] * 5))
        close(d_u[k], central(f_u, us[k], control_steps(us[k])))


@pytest.mark.parametrize("name", ["e1.slip", "path.slip", "circle.slip"])
def test_target_map_jacobians_against_central_differences(name):
    tm = slipc.load(SPECS / name).problem().target_map()
    x0 = tm.reference_apex + np.array([0.0, 0.03, 0.02, -0.02, 0.001])
    u = tm.reference_unknowns()
    f_u, f_x = tm.jacobian(x0, u)
    assert f_u.shape == (len(tm.equations), len(tm.unknowns)) and f_x.shape == (len(tm.equations), 5)
    close(f_u, central(lambda v: tm.residual(x0, v), u, control_steps(u)))
    close(f_x, central(lambda x: tm.residual(x, u), x0, [1e-5] * 5))
    # Scaled, as Newton sees it: F = S (f - f*) over U / scale.
    s, r = tm.scales, tm.row_scales
    g_u, g_x = tm.jacobian(x0, u / s, scaled=True)
    np.testing.assert_allclose(g_u, r[:, None] * f_u * s[None, :], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(g_x, r[:, None] * f_x, rtol=1e-12, atol=1e-14)


def test_target_map_vanishes_at_the_reference(e1):
    tm = e1.target_map()
    r = tm.residual(tm.reference_apex, tm.reference_unknowns())
    assert r.shape == (len(tm.equations),) and np.max(np.abs(r)) < 1e-9
