"""Every exception type of the package, each raised by a constructed input, with the
attributes the CLI's JSON error object carries (and, where a CLI command fails the same
way, that very object)."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

import slipc
from conftest import SPECS

E1 = (SPECS / "e1.slip").read_text()


def test_spec_error_has_code_location_message_and_rendering(cli, tmp_path):
    bad = tmp_path / "bad.slip"
    bad.write_text("model m {\n    mass = 72.7 kg\n}\nproblem p {")
    with pytest.raises(slipc.SpecError) as info:
        slipc.load(bad)
    e = info.value
    assert isinstance(e, ValueError)
    assert (e.code, e.line, e.column) == ("E0101", 4, 12)
    assert e.message == "expected a field (`name = value`), a block or `}`, found end of input"
    # str(e) is the rendered diagnostic: the source line, underlined, with its location.
    assert "problem p {" in str(e) and f"{bad}:4:12" in str(e) and "E0101" in str(e)
    status, doc = cli("check", str(bad))
    assert status == 2 and e.to_dict() == doc["error"]
    assert pickle.loads(pickle.dumps(e)).to_dict() == e.to_dict()


def test_spec_error_from_text_names_the_string():
    with pytest.raises(slipc.SpecError) as info:
        slipc.loads(E1.replace("mass = 72.7 kg", "mass = 72.7 m"), path="mine.slip")
    assert info.value.code.startswith("E0") and "mine.slip" in str(info.value)


def test_an_impossible_gait_is_a_located_spec_error():
    spec = slipc.loads(E1.replace("leg = 0.97 m", "leg = 97 m"))
    with pytest.raises(slipc.SpecError) as info:
        spec.problem()
    assert info.value.code == "gait" and info.value.line == 14


@pytest.mark.parametrize(
    "call",
    [
        lambda p: slipc.load(SPECS / "e1.slip").problem("nope"),
        lambda p: p.solve({"q": 0.1}),
        lambda p: p.solve({"y": 1e3}),
        lambda p: p.simulate(steps=0),
        lambda p: p.simulate(policy="sometimes"),
        lambda p: p.simulate(steps=2, disturb=[(3, {"y": 0.01})]),
        lambda p: p.domain(slice={"x": (-1, 1)}, grid=(3, 3)),
        lambda p: p.domain(slice={"x": (-1, 1), "w": (0, 1)}, grid=(3, 3)),
        lambda p: p.domain(slice={"x": (-1, 1), "y": (0, 1)}, grid=(0, 3)),
        lambda p: p.target_map().residual(p.reference_apexes[0], np.zeros(3)),
        lambda p: slipc.map([0, 8, 0, 0], [0.48, 0, 18000, 18000]),
        lambda p: slipc.map([0, 8, 0, 0, 1.0], [0.48, 0, 18000]),
        lambda p: slipc.map([0, 8, 0, 0, np.nan], [0.48, 0, 18000, 18000]),
        lambda p: slipc.map([0, 8, 0, 0, 1.0], [0.48, 0, 18000, 18000], tolerance=1.0),
        lambda p: slipc.map_many(np.zeros((2, 5)), np.zeros((3, 4))),
        lambda p: slipc.map_many(np.zeros((2, 5)), np.zeros((2, 4)), on_error="ignore"),
        lambda p: slipc.Model(mass=-1.0),
        lambda p: slipc.load(SPECS / "e1.slip").model("nope"),
        lambda p: slipc.load(SPECS / "e1.slip").gait("nope"),
    ],
)
def test_usage_errors(e1, call):
    with pytest.raises(slipc.UsageError) as info:
        call(e1)
    assert isinstance(info.value, ValueError) and info.value.code.startswith("usage")


def test_solve_error_for_a_problem_that_is_not_square():
    p = slipc.loads(E1.replace("kc[0] = kc[1] = kd[1] = k*", "")).problem()
    assert p.check().conditions[0].holds is False
    with pytest.raises(slipc.SolveError) as info:
        p.solve({"y": 0.01})
    assert info.value.code == "condition.1" and info.value.boundary == "condition.1"


def test_solve_error_beyond_a_fold_says_how_far(cli):
    with pytest.raises(slipc.SolveError) as info:
        slipc.load(SPECS / "e1.slip").problem().solve({"y": 0.05, "xd": -0.1})
    e = info.value
    assert e.boundary == "fold" and 0 < e.reached < 1 and len(e.u) == 8


def test_domain_error_when_the_map_leaves_its_domain(cli):
    apex, u = [0.0, 8.0, 0.0, 0.0, 0.3], [0.48, 0.0, 18000.0, 18000.0]
    with pytest.raises(slipc.DomainError) as info:
        slipc.map(apex, u)
    e = info.value
    assert e.code == "domain.touchdown_unreachable" and e.leave == "touchdown_unreachable" and e.step == 0
    status, doc = cli("map", "--apex", ",".join(map(repr, apex)), "--controls", ",".join(map(repr, u)))
    assert status == 1 and e.to_dict() == doc["error"]
    # A batch names the row, or gives NaN where asked.
    xs = np.array([[0.0, 8.0, 0.0, 0.0, 1.0], apex])
    us = np.array([u, u])
    with pytest.raises(slipc.DomainError, match="row 1"):
        slipc.map_many(xs, us)
    out = slipc.map_many(xs, us, on_error="nan")
    assert np.all(np.isfinite(out[0])) and np.all(np.isnan(out[1]))


def test_domain_map_error_when_the_reference_cannot_start_it():
    p = slipc.load(SPECS / "one_step_path.slip").problem()
    with pytest.raises(slipc.DomainMapError) as info:
        p.domain(slice={"x": (-1, 1), "y": (-1, 1)}, grid=(3, 3))
    assert info.value.code == "domain" and "singular" in str(info.value)


def test_file_error_for_a_missing_file(tmp_path):
    with pytest.raises(slipc.FileError) as info:
        slipc.load(tmp_path / "missing.slip")
    assert isinstance(info.value, OSError) and info.value.code == "io"


def test_internal_error_is_the_fallback_class():
    # No constructed input reaches a broken invariant; the class is what any unknown code
    # becomes.
    e = slipc._errors.from_failure('{"code": "internal", "message": "bug"}')
    assert isinstance(e, slipc.InternalError) and str(e) == "bug"


def test_every_exception_is_a_slipc_error():
    for cls in (
        slipc.SpecError,
        slipc.UsageError,
        slipc.SolveError,
        slipc.DomainError,
        slipc.DomainMapError,
        slipc.FileError,
        slipc.InternalError,
    ):
        assert issubclass(cls, slipc.SlipcError)
