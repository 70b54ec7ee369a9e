"""Declared hybrid models from Python (docs/models.md): the names, `Spec.check()` equal to
`slipc check SPEC --json`, and a step with its exact Jacobians."""

from __future__ import annotations

import math

import slipc

from conftest import ROOT

WHEEL = ROOT / "specs" / "models" / "rimless_wheel.slip"


def test_declared_models_are_listed_and_checked_as_the_cli_does(cli):
    spec = slipc.load(WHEEL)
    assert spec.declared_models == ["rimless_wheel"]
    assert spec.problems == []
    doc = spec.check()
    assert doc.holds is True
    assert doc.models[0]["model"] == "rimless_wheel"
    status, theirs = cli("check", "specs/models/rimless_wheel.slip")
    assert status == 0
    # The same document but for the path it names the spec by.
    assert theirs["models"] == doc.models


def test_a_declared_step_meets_the_wheels_closed_form():
    spec = slipc.load(WHEEL)
    g, l, s, a, w0 = 9.81, 1.0, 0.08, 0.3, 1.5
    k, c = 2 * g / l, math.cos(2 * a)
    w1 = math.sqrt(c * c * (w0 * w0 + k * (1 - math.cos(s + a))) - k * (1 - math.cos(a - s)))
    nxt, d_coords, d_controls = spec.declared_step("rimless_wheel", [w0], [a])
    assert abs(nxt[0] - w1) < 1e-11
    assert abs(d_coords[0, 0] - c * c * w0 / w1) < 1e-9
    assert d_controls.shape == (1, 1)


def test_a_declared_step_with_the_wrong_coordinates_is_refused_in_words():
    spec = slipc.load(WHEEL)
    try:
        spec.declared_step("rimless_wheel", [1.0, 2.0], [0.3])
    except slipc.UsageError as e:
        assert "takes 1 coordinates (angled)" in str(e)
    else:
        raise AssertionError("accepted two coordinates")
