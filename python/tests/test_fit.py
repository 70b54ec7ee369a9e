"""`problem.fit(data)` is `slipc fit SPEC DATA --json` (issue 14): the same document, key for
key, on synthetic maneuvers written by the CLI; a noise-free fit gives back the truth; a bad
file raises the located `data` error the CLI prints."""

from __future__ import annotations

import subprocess

import pytest

import slipc

from conftest import SPECS, _binary, skip_unless_ci

SPEC = SPECS / "fit_e1_family.slip"


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    exe = _binary()
    if exe is None:
        skip_unless_ci("no slipc binary to synthesize data with")
    out = tmp_path_factory.mktemp("fit") / "e1.csv"
    subprocess.run(
        [exe, "fit", str(SPEC), "--synthesize", "12", "--truth", "a=0.3", "--noise",
         "kc=200,theta=0.002", "--seed", "3", "--out", str(out)],
        check=True, capture_output=True,
    )
    return out


def test_fit_equals_the_cli_document(data, cli):
    status, doc = cli("fit", str(SPEC), str(data))
    assert status == 0
    got = slipc.load(SPEC).problem().fit(data)
    assert got.to_dict() == doc
    a = got.parameters[0]
    assert a["name"] == "a" and abs(a["value"] - 0.3) < 5 * a["stderr"]


def test_noise_free_maneuvers_give_back_the_truth(tmp_path):
    exe = _binary()
    if exe is None:
        skip_unless_ci("no slipc binary to synthesize data with")
    out = tmp_path / "clean.csv"
    subprocess.run(
        [exe, "fit", str(SPEC), "--synthesize", "4", "--truth", "a=0.3", "--seed", "1", "--out", str(out)],
        check=True, capture_output=True,
    )
    doc = slipc.load(SPEC).problem().fit(out, starts=1).to_dict()
    assert abs(doc["parameters"][0]["value"] - 0.3) < 1e-8


def test_a_bad_file_is_located(tmp_path, cli):
    bad = tmp_path / "bad.csv"
    bad.write_text("x,xd,y,yd,z,theta0\n0,1,abc,0,0.9,0.4\n")
    with pytest.raises(slipc.ObservationsError) as info:
        slipc.load(SPEC).problem().fit(bad)
    e = info.value
    assert (e.code, e.line, e.column) == ("data", 2, 3)
    status, doc = cli("fit", str(SPEC), str(bad))
    assert status == 2 and e.to_dict() == doc["error"]
    with pytest.raises(slipc.UsageError):
        slipc.load(SPEC).problem().fit(bad, starts=0)


def test_synthesize_is_the_clis(tmp_path):
    exe = _binary()
    if exe is None:
        skip_unless_ci("no slipc binary to compare with")
    out = tmp_path / "cli.csv"
    subprocess.run(
        [exe, "fit", str(SPEC), "--synthesize", "5", "--truth", "a=0.3", "--noise", "kc=200,theta=0.002",
         "--seed", "3", "--out", str(out)],
        check=True, capture_output=True,
    )
    mine = tmp_path / "py.csv"
    p = slipc.load(SPEC).problem()
    text = p.synthesize(5, truth={"a": 0.3}, noise={"kc": 200, "theta": 0.002}, seed=3, out=mine)
    assert text == out.read_text() == mine.read_text()
    with pytest.raises(slipc.UsageError, match="not a parameter"):
        p.synthesize(2, truth={"nope": 1.0})


def test_compare_ranks_specs_as_the_cli_does(data, cli):
    status, doc = cli("fit", str(SPEC), str(data), "--compare", str(SPEC))
    p = slipc.load(SPEC).problem()
    got = p.fit(data, compare=[slipc.load(SPEC).problem()])
    assert status == 0 and got.to_dict() == doc


DAMPED = SPECS / "models" / "damped_slip.slip"


def test_a_declared_problem_fits_and_synthesizes_as_the_cli_does(tmp_path, cli):
    # `DeclaredProblem.fit` and `.synthesize` are `slipc fit --problem NAME` on a declared
    # model (docs/fitting.md, "Fitting a declared model"): the same CSV, the same document,
    # in the model's names.
    exe = _binary()
    if exe is None:
        skip_unless_ci("no slipc binary to compare with")
    p = slipc.load(DAMPED).declared_problem("e1_family")
    out = tmp_path / "damped.csv"
    args = ["--synthesize", "4", "--truth", "a=0.3", "--noise", "theta=0.002,phi=0.002,kc=200,kd=200", "--seed", "2"]
    cli_csv = subprocess.run(
        [exe, "fit", str(DAMPED), "--problem", "e1_family", *args], check=True, capture_output=True, text=True
    ).stdout
    text = p.synthesize(4, truth={"a": 0.3}, noise={"theta": 0.002, "phi": 0.002, "kc": 200, "kd": 200}, seed=2, out=out)
    assert text == cli_csv and out.read_text() == cli_csv
    assert text.startswith("x,xd,y,yd,z,theta0,phi0,kc0,kd0,")
    status, doc = cli("fit", str(DAMPED), str(out), "--problem", "e1_family", "--starts", "1")
    assert status == 0
    got = p.fit(out, starts=1)
    assert got.to_dict() == doc
    assert got.parameters[0]["name"] == "a" and doc["units"][2] == "N/m"
    with pytest.raises(slipc.ObservationsError) as info:
        slipc.load(SPECS / "models" / "walker.slip").declared_problem("speed_family").fit(out)
    assert (info.value.code, info.value.line, info.value.column) == ("data", 1, 1)
