"""The package's numbers are the CLI's, bit for bit: every report's ``to_dict()`` equals the
``--json`` document of the same command, and the arrays hold exactly the document's values.
JSON carries doubles in shortest round-trip form, so equal documents mean equal bits."""

from __future__ import annotations

import numpy as np
import pytest

import slipc
from conftest import SPECS

CHECKED = ["e1.slip", "one_step_path.slip", "path.slip", "circle.slip", "compass.slip"]


@pytest.mark.parametrize("name", CHECKED)
def test_check_is_the_cli_document(cli, name):
    status, doc = cli("check", f"specs/{name}")
    r = slipc.load(SPECS / name).problem().check()
    assert r.to_dict() == doc
    assert status == (0 if r.holds else 1)
    assert [c.number for c in r.conditions] == [1, 2, 3]
    assert np.array_equal(r.singular_values, np.array(doc["singular_values"]))
    assert [m.value for m in r.margins] == [m["value"] for m in doc["margins"]]


def test_check_blames_the_one_step_path_block():
    r = slipc.load(SPECS / "one_step_path.slip").problem().check()
    assert not r.holds and not r
    assert r.conditions[2].holds is False
    assert r.blame is not None and r.blame.columns == ["phi[0]"]
    assert set(r.blame.rows) == {"y", "yd"}


def test_solve_is_the_cli_document(cli, e1):
    status, doc = cli("solve", "specs/e1.slip", "--perturb", "y=0.05")
    sol = e1.solve(perturb={"y": 0.05})
    assert status == 0
    assert sol.to_dict() == doc
    want = np.array([[u[k] for k in slipc.CONTROLS] for u in doc["controls"]])
    assert sol.controls.shape == (2, 4) and np.array_equal(sol.controls, want)
    assert sol.apexes.shape == (3, 5)
    assert np.array_equal(sol.apexes[-1], np.array([doc["apexes"][-1][k] for k in slipc.APEX]))
    assert sol.residual == doc["residual"] and sol.residual < 1e-9


def test_solve_all_is_the_cli_document(cli, e1):
    status, doc = cli("solve", "specs/e1.slip", "--perturb", "x=-1,y=-0.2", "--all")
    assert status == 0
    found = e1.solve_all({"x": -1.0, "y": -0.2})
    assert found.to_dict() == doc
    assert len(found.solutions) == len(doc["solutions"]) >= 3
    assert found.solutions[0].to_dict()["straight"] is True
    assert found.parities == [s["parity"] for s in doc["solutions"]]
    assert found.sheets == [s["sheet"] for s in doc["solutions"]] and found.sheets[0] == 1
    assert np.array_equal(found.one_step_distances, [s["one_step_distance"] for s in doc["solutions"]])
    assert found.solutions[0].controls.shape == (2, 4)
    status, doc = cli("solve", "specs/e1.slip", "--perturb", "x=-1,y=-0.2", "--all", "--starts", "0")
    assert e1.solve_all({"x": -1.0, "y": -0.2}, starts=0).to_dict() == doc
    with pytest.raises(slipc.UsageError, match="beyond the limit of 10000"):
        e1.solve_all(starts=100000)


def test_solve_all_on_uneven_ground_is_the_cli_document(cli, e1):
    status, doc = cli("solve", "specs/e1.slip", "--perturb", "ground[0]=-10cm", "--all")
    assert status == 0 and doc["ground"] == [-0.1, -0.1]
    found = e1.solve_all({"ground[0]": "-10cm"})
    assert found.to_dict() == doc
    assert found.sheets == [1, 2, 3]
    with pytest.raises(slipc.UsageError, match="has a horizon of 2 steps"):
        e1.solve_all({"ground[2]": -0.01})


def test_solve_failure_is_the_cli_error(cli):
    status, doc = cli("solve", "specs/path.slip", "--perturb", "xd=-0.3")
    with pytest.raises(slipc.SolveError) as info:
        slipc.load(SPECS / "path.slip").problem().solve({"xd": -0.3})
    e = info.value
    assert status == 1
    assert e.to_dict() == doc["error"]
    assert e.code == "solve.fold" and e.boundary == "fold"
    assert 0 < e.reached < 1 and e.reached == doc["error"]["detail"]["reached"]
    assert "continued up to xd" in str(e)


def test_gait_is_the_cli_document(cli):
    spec = slipc.load(SPECS / "circle.slip")
    status, doc = cli("gait", "specs/circle.slip")
    assert status == 0
    assert [spec.gait(n).to_dict() for n in spec.gaits] == doc["gaits"]
    g = spec.gait(spec.gaits[0])
    assert g.apex.shape == (5,) and g.controls.shape[1] == 4
    assert g.contact_time == doc["gaits"][0]["contact_time"]


def test_gait_sweep_is_the_cli_document(cli):
    spec = slipc.load(SPECS / "e1.slip")
    status, doc = cli("gait", "specs/e1.slip", "--sweep", "running.contact_speed=6m/s:7m/s:0.5m/s")
    assert status == 0
    sweep = spec.gait_sweep("running.contact_speed", "6m/s", "7m/s", "0.5m/s")
    assert sweep.to_dict() == doc
    assert sweep.end is None and [r["value"] for r in sweep.rows] == [6.0, 6.5, 7.0]
    assert sweep.gaits[0].contact_speed == doc["rows"][0]["gait"]["contact_speed"]
    # Floats are SI, as a bare number on the command line.
    assert spec.gait_sweep("running.contact_speed", 6.0, 7.0, 0.5).to_dict() == doc
    with pytest.raises(slipc.UsageError, match="is a model"):
        spec.gait_sweep("sprinter.mass", "70kg", "80kg", "1kg")


def _args(apex, controls):
    args = ["--apex", ",".join(repr(float(v)) for v in apex)]
    for u in np.reshape(controls, (-1, 4)):
        args += ["--controls", ",".join(repr(float(v)) for v in u)]
    return args


@pytest.mark.parametrize("spec", [None, "e1.slip", "circle.slip"])
def test_map_is_the_cli_document(cli, e1, spec):
    sol = e1.solve({"y": 0.05, "xd": 0.02})
    x0, u = sol.apexes[0], sol.controls
    model = None if spec is None else slipc.load(SPECS / spec).model()
    status, doc = cli("map", *([] if spec is None else [f"specs/{spec}"]), *_args(x0, u))
    assert status == 0
    xn, d_apex, d_u = slipc.map(x0, u, model=model)
    assert np.array_equal(xn, np.array([doc["apexes"][-1][k] for k in slipc.APEX]))
    assert np.array_equal(d_apex, np.array(doc["jacobian"]["apex"]))
    assert np.array_equal(d_u, np.array(doc["jacobian"]["controls"]))
    # Values without Jacobians are the same bits (the real part of the dual pass).
    assert np.array_equal(slipc.map(x0, u, model=model, jacobian=False), xn)
    # A tolerance, as on the command line.
    status, doc = cli("map", *_args(x0, u), "--tolerance", "1e-12")
    assert np.array_equal(
        slipc.map(x0, u, jacobian=False, tolerance=1e-12), np.array([doc["apexes"][-1][k] for k in slipc.APEX])
    )


def test_map_many_is_map_row_by_row(e1):
    rng = np.random.default_rng(7)
    x0 = e1.reference_apexes[0]
    sol = e1.solve({})
    n = 64
    xs = x0 + rng.normal(scale=[0, 0.05, 0.02, 0.05, 0.005], size=(n, 5))
    us = sol.controls.reshape(1, -1) + rng.normal(scale=[0.005, 0.005, 100, 100] * 2, size=(n, 8))
    nxt, da, du = slipc.map_many(xs, us, jacobian=True)
    assert nxt.shape == (n, 5) and da.shape == (n, 5, 5) and du.shape == (n, 5, 8)
    for k in range(n):
        a, b, c = slipc.map(xs[k], us[k])
        assert np.array_equal(nxt[k], a) and np.array_equal(da[k], b) and np.array_equal(du[k], c)
    assert np.array_equal(slipc.map_many(xs, us), nxt)


def test_simulate_is_the_cli_document(cli, e1):
    status, doc = cli("simulate", "specs/e1.slip", "--perturb", "y=0.1", "--steps", "4", "--disturb", "2:xd=0.05")
    run = e1.simulate(perturb={"y": 0.1}, steps=4, disturb=[(2, {"xd": 0.05})])
    assert status == 0 and run.completed
    assert run.to_dict() == doc
    assert run.apexes.shape == (4, 5) and run.controls.shape == (4, 4) and run.times.shape == (4, 4)
    assert np.array_equal(run.distance, np.array([s["distance"] for s in doc["steps"]]))


def test_domain_is_the_cli_document(cli, e1):
    status, doc = cli("domain", "specs/e1.slip", "--slice", "x=-1:1,y=-0.5:0.5", "--grid", "7x5")
    m = e1.domain(slice={"x": (-1, 1), "y": (-0.5, 0.5)}, grid=(7, 5))
    assert status == 0
    assert m.to_dict() == doc
    assert m.summary == doc["summary"]


def test_target_map_scaled_is_what_compile_prints(cli, e1):
    status, doc = cli("compile", "specs/e1.slip")
    tm = e1.target_map()
    u = tm.reference_unknowns(scaled=True)
    x0 = tm.reference_apex
    assert np.array_equal(u, np.array(doc["reference"]["unknowns"]))
    assert np.array_equal(tm.residual(x0, u, scaled=True), np.array(doc["residual"]))
    f_u, _ = tm.jacobian(x0, u, scaled=True)
    assert np.array_equal(f_u, np.array(doc["jacobian"]))
    assert tm.unknowns[0].endswith("[0]") and len(tm.unknowns) == doc["horizon"] * 4
