"""Problems on declared models from Python (docs/models.md): the check and the law are the
CLI's documents, and a law's controls meet its criteria."""

from __future__ import annotations

import slipc

from conftest import ROOT

WALKER = ROOT / "specs" / "models" / "walker.slip"


def _without_overrides(doc):
    return {k: v for k, v in doc.items() if k not in ("schema", "overrides")}


def test_declared_problems_and_gaits_are_listed():
    spec = slipc.load(WALKER)
    assert spec.declared_problems == ["speed", "lateral", "speed_family"]
    assert spec.declared_gaits == ["walk"]
    g = spec.declared_gait("walk")
    assert g.residual < 1e-11
    assert g.coordinate_names == ["xd", "y", "yd", "z", "zd", "ax", "ay"]
    z = g.coordinate_names.index("z")
    assert abs(g.coordinates[z] - 0.97871351698153) < 1e-9
    assert abs(g.next[z] - g.coordinates[z]) < 1e-9


def test_a_declared_check_is_the_clis(cli):
    spec = slipc.load(WALKER)
    p = spec.declared_problem("speed")
    assert p.model == "walker" and p.horizon == 2
    assert p.control_names == ["theta", "phi", "k"]
    report = p.check()
    assert report.holds
    status, theirs = cli("check", "specs/models/walker.slip", "--problem", "speed")
    assert status == 0
    assert _without_overrides(theirs) == _without_overrides(report.to_dict())


def test_a_declared_solve_is_the_clis_and_corrects_the_speed(cli):
    spec = slipc.load(WALKER)
    p = spec.declared_problem("speed")
    s = p.solve({"xd": "5cm/s"})
    status, theirs = cli("solve", "specs/models/walker.slip", "--problem", "speed", "--perturb", "xd=5cm/s")
    assert status == 0
    assert _without_overrides(theirs) == _without_overrides(s.to_dict())
    xd = p.coordinates.index("xd")
    assert abs(s.sections[0, xd] - p.reference_sections[0, xd] - 0.05) < 1e-15
    assert abs(s.sections[-1, xd] - p.reference_sections[-1, xd]) < 1e-9
    assert s.controls.shape == (2, 3)


def test_a_declared_perturbation_of_no_coordinate_is_refused_in_words():
    spec = slipc.load(WALKER)
    p = spec.declared_problem("speed")
    try:
        p.solve({"x": 0.1})
    except slipc.SlipcError as e:
        assert "not a section coordinate of model `walker`" in str(e)
    else:
        raise AssertionError("accepted a perturbation of `x`")


def test_declared_gains_are_the_clis(cli, tmp_path):
    spec = slipc.load(WALKER)
    p = spec.declared_problem("speed")
    out = tmp_path / "g.csv"
    report = p.check(gains=True, gains_csv=out)
    g = report.gains
    assert g["at"] == "reference" and len(g["rows"]) == 4
    assert out.read_text().splitlines()[0].startswith("unknown,unit,xd [unit per m/s]")
    status, theirs = cli("check", "specs/models/walker.slip", "--problem", "speed", "--gains")
    assert status == 0
    assert theirs["gains"] == g
    s = p.solve({"xd": 0.02}, gains=True)
    assert s.gains["at"] == "solution"


def test_a_declared_domain_map_is_the_clis(cli, tmp_path):
    """``DeclaredProblem.domain`` makes the map ``slipc domain`` makes (the same document), in
    the model's coordinates and units, with one control column per declared control."""
    p = slipc.load(ROOT / "specs" / "models" / "slip3d.slip").declared_problem("e1")
    m = p.domain(slice={"x": ("-50cm", "50cm"), "y": (-0.5, 0.5)}, grid=(3, 3), csv=tmp_path / "d.csv")
    status, theirs = cli(
        "domain", "specs/models/slip3d.slip", "--slice", "x=-0.5:0.5,y=-0.5:0.5", "--grid", "3x3"
    )
    assert status == 0
    assert _without_overrides(theirs) == _without_overrides(m.to_dict())
    assert m.in_domain.shape == (3, 3) and m.in_domain.all()
    assert m.controls.shape == (3, 3, 2, len(p.control_names))
    head = (tmp_path / "d.csv").read_text().splitlines()[0]
    assert "x [m]" in head and "kc0 [N/m]" in head


def test_a_declared_slice_names_the_models_coordinates():
    p = slipc.load(WALKER).declared_problem("speed")
    try:
        p.domain(slice={"x": (-0.1, 0.1), "y": (-0.1, 0.1)}, grid=(3, 3))
    except slipc.UsageError as e:
        assert "is not a section coordinate of model `walker` (xd, y, yd, z, zd, ax, ay)" in str(e)
    else:
        raise AssertionError("a slice along `x` on the walker was accepted")


def test_declared_solve_all_is_the_clis(cli):
    p = slipc.load(ROOT / "specs" / "models" / "slip3d.slip").declared_problem("e1")
    found = p.solve_all({"y": "10cm"}, starts=8)
    status, theirs = cli("solve", "specs/models/slip3d.slip", "--perturb", "y=0.1", "--all", "--starts", "8")
    assert status == 0
    assert _without_overrides(theirs) == _without_overrides(found.to_dict())
    assert found.sheets[:2] == [1, 2] and found.to_dict()["solutions"][0]["straight"]
    assert all(s.residual < 1e-9 for s in found.solutions)


def test_a_declared_run_is_the_clis_and_corrects_the_speed_in_two_steps(cli, tmp_path):
    p = slipc.load(WALKER).declared_problem("speed")
    run = p.simulate({"xd": "3cm/s"}, steps=4, policy="schedule", disturb=[(3, {"zd": 0.001})],
                     trajectory=True, csv=tmp_path / "steps.csv")
    status, theirs = cli(
        "simulate", "specs/models/walker.slip", "--problem", "speed", "--perturb", "xd=3cm/s",
        "--steps", "4", "--policy", "schedule", "--disturb", "3:zd=0.001", "--trajectory",
    )
    assert status == 0
    assert _without_overrides(theirs) == _without_overrides(run.to_dict())
    assert run.completed and run.stop is None
    assert run.sections.shape == (4, 7) and run.controls.shape == (4, 3)
    xd = run.coordinate_names.index("xd")
    # The speed is the gait's after the schedule's two steps.
    assert abs(run.sections[1, xd] - run.references[1, xd]) < 1e-9
    assert run.criteria_distance[1] < 1e-9 and run.criteria_distance[0] > 1e-3
    t = run.trajectory
    assert t["state"].shape == (len(t["time"]), len(run.state_names))
    assert set(t["phase"]) == {"single", "double"}
    assert (tmp_path / "steps.csv").read_text().startswith("step,planned,start_time [s],")


def test_a_declared_run_that_folds_keeps_its_steps():
    p = slipc.load(WALKER).declared_problem("speed")
    run = p.simulate({"xd": 0.03}, steps=4)
    assert not run.completed
    assert run.stop["step"] == 2 and run.stop["error"]["code"] == "solve.fold"
    assert run.sections.shape == (1, 7)
    try:
        p.simulate({"xd": 0.01}, policy="both")
    except slipc.UsageError as e:
        assert "both is for robustness studies" in str(e)
    else:
        raise AssertionError("policy both was accepted for one run")


def test_a_declared_compile_is_the_clis(cli):
    p = slipc.load(WALKER).declared_problem("lateral")
    c = p.compile()
    status, theirs = cli("compile", "specs/models/walker.slip", "--problem", "lateral")
    assert status == 0
    assert _without_overrides(theirs) == _without_overrides(c.to_dict())
    assert c.jacobian.shape == (len(c.to_dict()["equations"]), len(c.to_dict()["unknowns"]))
    assert (c.singular_values > 0).all()


def test_a_declared_reach_is_the_clis_and_its_rows_are_the_csvs(cli, tmp_path):
    p = slipc.load(WALKER).declared_problem("speed")
    csv = tmp_path / "reached.csv"
    r = p.reach({"yd": "5cm/s"}, control_range={"theta": ("10deg", "30deg"), "k": (15000.0, 25000.0)}, samples=200,
                seed=2, csv=csv)
    status, theirs = cli(
        "reach", "specs/models/walker.slip", "--problem", "speed", "--perturb", "yd=5cm/s",
        "--control-range", "theta=10deg:30deg,k=15000:25000", "--samples", "200", "--seed", "2",
    )
    assert status == 0
    assert _without_overrides(theirs) == _without_overrides(r.to_dict())
    assert r.reached_columns == ["theta", "phi", "k", "xd", "y", "yd", "z", "zd", "ax", "ay", "distance"]
    assert r.reached.shape == (r.in_domain, 11)
    import numpy as np

    rows = np.loadtxt(csv, delimiter=",", skiprows=1, ndmin=2)
    assert np.array_equal(rows, r.reached)
    assert r.reached[:, -1].min() == r.nearest["distance"]
    assert ((r.reached[:, 2] >= 15000.0) & (r.reached[:, 2] <= 25000.0)).all()


def test_a_declared_reach_refuses_a_control_the_model_lacks():
    p = slipc.load(WALKER).declared_problem("speed")
    try:
        p.reach(control_range={"stiffness": (1.0, 2.0)}, samples=5)
    except slipc.SlipcError as e:
        assert "`stiffness` is not a control of model `walker`" in str(e)
    else:
        raise AssertionError("an unknown control was accepted")


def test_a_declared_robustness_study_is_the_clis(cli):
    p = slipc.load(WALKER).declared_problem("speed")
    r = p.robustness({"xd": "5mm/s", "zd": 0.002}, runs=6, seed=4, steps=3)
    status, theirs = cli(
        "simulate", "specs/models/walker.slip", "--problem", "speed", "--noise", "xd=5mm/s,zd=0.002",
        "--runs", "6", "--seed", "4", "--steps", "3",
    )
    assert status == 0
    assert _without_overrides(theirs) == _without_overrides(r.to_dict())
    assert [q["policy"] for q in r.to_dict()["policies"]] == ["first-step", "schedule"]
    try:
        p.robustness({"xd": -0.1}, runs=2)
    except slipc.SlipcError as e:
        assert "a standard deviation must be finite and at least 0" in str(e)
    else:
        raise AssertionError("a negative sigma was accepted")


def test_a_declared_model_on_a_step_down_is_the_clis(cli, tmp_path):
    """`ground[j]` in a declared perturbation and `terrain` of a declared run: the CLI's
    documents (docs/models.md, "The ground")."""
    p = slipc.load(ROOT / "specs" / "models" / "slip3d.slip").declared_problem("e1")
    s = p.solve({"ground[0]": "-10cm"})
    status, theirs = cli("solve", "specs/models/slip3d.slip", "--problem", "e1", "--perturb", "ground[0]=-10cm")
    assert status == 0
    assert _without_overrides(theirs) == _without_overrides(s.to_dict())
    assert s.to_dict()["ground"] == [-0.1, -0.1]
    profile = tmp_path / "down.txt"
    profile.write_text("-10cm\n")
    run = p.simulate(steps=4, policy="schedule", terrain=profile)
    status, theirs = cli(
        "simulate", "specs/models/slip3d.slip", "--problem", "e1", "--steps", "4",
        "--policy", "schedule", "--terrain", str(profile),
    )
    assert status == 0
    assert _without_overrides(theirs) == _without_overrides(run.to_dict())
    assert [st["ground"] for st in run.to_dict()["steps"]] == [-0.1] * 4
    try:
        slipc.load(ROOT / "specs" / "models" / "damped_slip.slip").declared_problem("e1").solve(
            {"ground[0]": -0.05}
        )
    except slipc.SlipcError as e:
        assert "never reads `ground`" in str(e)
    else:
        raise AssertionError("a model that never reads ground took a height")


def test_reach_onto_a_step_down_is_the_clis(cli):
    """`ground[0]` in `reach`'s perturbation, on the built-in SLIP and the declared one."""
    for spec, extra in (("specs/e1.slip", []), ("specs/models/slip3d.slip", ["--problem", "e1"])):
        s = slipc.load(ROOT / spec)
        p = s.declared_problem("e1") if extra else s.problem("e1")
        r = p.reach({"ground[0]": "-10cm"}, samples=200)
        status, theirs = cli("reach", spec, *extra, "--perturb", "ground[0]=-10cm", "--samples", "200")
        assert status == 0
        assert _without_overrides(theirs) == _without_overrides(r.to_dict())
        assert r.to_dict()["ground"] == -0.1
