"""Python does everything the CLI does: every command of ``slipc --help`` and every option of
``slipc COMMAND --help`` has its Python twin here, and the twin's parameter exists. A new CLI
option without a Python twin (or a twin renamed away) fails this test.

The table says where each option lives in Python. Options that choose an output format the
package never needs (``--json``: every Python call returns the document; ``--emit``) or select
what Python selects by object (``--set`` on ``load``, ``--problem`` on ``Spec.problem``) are
mapped to where that choice is made. Only ``lsp`` has no twin: it is an editor protocol over
stdio, not a computation."""

from __future__ import annotations

import inspect
import os
import re
import subprocess

import pytest

import slipc
from conftest import ROOT, _binary, skip_unless_ci

P = slipc.Problem
LOAD = (slipc.load, "set")
PROBLEM = (slipc.Spec.problem, "name")
JSON = (slipc.Problem.check, None)  # every call returns the document `--json` prints

TWINS = {
    "check": {
        None: P.check,
        "--set": LOAD,
        "--problem": PROBLEM,
        "--json": JSON,
        "--gains": (P.check, "gains"),
        "--gains-csv": (P.check, "gains_csv"),
    },
    "compile": {None: P.compile, "--set": LOAD, "--problem": PROBLEM, "--emit": JSON, "--json": JSON},
    "gait": {
        None: slipc.Spec.gait,
        "--set": LOAD,
        "--gait": (slipc.Spec.gait, "name"),
        "--json": JSON,
        "--sweep": (slipc.Spec.gait_sweep, "name"),
        "--csv": (slipc.Spec.gait_sweep, "csv"),
    },
    "map": {
        None: slipc.map,
        "--set": LOAD,
        "--model": (slipc.Spec.model, "name"),
        "--apex": (slipc.map, "apex"),
        "--controls": (slipc.map, "controls"),
        "--mass": (slipc.Model, "mass"),
        "--leg": (slipc.Model, "leg"),
        "--gravity": (slipc.Model, "gravity"),
        "--tolerance": (slipc.map, "tolerance"),
        "--json": JSON,
    },
    "solve": {
        None: P.solve,
        "--set": LOAD,
        "--perturb": (P.solve, "perturb"),
        "--problem": PROBLEM,
        "--json": JSON,
        "--all": (P.solve_all, None),
        "--starts": (P.solve_all, "starts"),
        "--gains": (P.solve, "gains"),
        "--gains-csv": (P.solve, "gains_csv"),
    },
    "simulate": {
        None: P.simulate,
        "--set": LOAD,
        "--perturb": (P.simulate, "perturb"),
        "--steps": (P.simulate, "steps"),
        "--policy": (P.simulate, "policy"),
        "--disturb": (P.simulate, "disturb"),
        "--problem": PROBLEM,
        "--json": JSON,
        "--csv": (P.simulate, "csv"),
        "--trajectory-csv": (P.simulate, "trajectory_csv"),
        "--trajectory": (P.simulate, "trajectory"),
        "--terrain": (P.simulate, "terrain"),
        "--figure": (P.simulate, "figure"),
        "--range": (P.simulate, "figure_style"),
        "--aspect": (P.simulate, "figure_style"),
        "--color-range": (P.simulate, "figure_style"),
        "--font-size": (P.simulate, "figure_style"),
        "--title": (P.simulate, "title"),
        "--noise": (P.robustness, "noise"),
        "--runs": (P.robustness, "runs"),
        "--seed": (P.robustness, "seed"),
    },
    "domain": {
        None: P.domain,
        "--set": LOAD,
        "--slice": (P.domain, "slice"),
        "--grid": (P.domain, "grid"),
        "--problem": PROBLEM,
        "--stripes": (P.domain, "stripes"),
        "--shard": (P.domain, "shard"),
        "--checkpoint": (P.domain, "checkpoint"),
        "--resume": (P.domain, "resume"),
        "--threads": (P.domain, "threads"),
        "--figure": (P.domain, "figure"),
        "--range": (P.domain, "figure_style"),
        "--aspect": (P.domain, "figure_style"),
        "--color-range": (P.domain, "figure_style"),
        "--font-size": (P.domain, "figure_style"),
        "--csv": (P.domain, "csv"),
        "--json": JSON,
        "--sheets": (P.domain, "sheets"),
    },
    "domain merge": {
        None: slipc.domain_merge,
        "--out": (slipc.domain_merge, "out"),
        "--figure": (slipc.domain_merge, "figure"),
        "--range": (slipc.domain_merge, "figure_style"),
        "--aspect": (slipc.domain_merge, "figure_style"),
        "--color-range": (slipc.domain_merge, "figure_style"),
        "--font-size": (slipc.domain_merge, "figure_style"),
        "--csv": (slipc.domain_merge, "csv"),
        "--json": JSON,
        "--sheets": (slipc.domain_merge, "sheets"),
    },
    "fmt": {None: slipc.fmt, "--check": (slipc.fmt, "check"), "--json": JSON},
    "synergies": {
        None: P.synergies,
        "--set": LOAD,
        "--problem": PROBLEM,
        "--slice": (P.synergies, "slice"),
        "--grid": (P.synergies, "grid"),
        "--runs": (P.synergies, "runs"),
        "--steps": (P.synergies, "steps"),
        "--noise": (P.synergies, "noise"),
        "--seed": (P.synergies, "seed"),
        "--shard": (P.synergies, "shard"),
        "--out": (P.synergies, "out"),
        "--threads": (P.synergies, "threads"),
        "--rank-by": (P.synergies, "rank_by"),
        "--top": (P.synergies, "top"),
        "--json": JSON,
        "--csv": (P.synergies, "csv"),
        "--figure": (P.synergies, "figure"),
        "--range": (P.synergies, "figure_style"),
        "--aspect": (P.synergies, "figure_style"),
        "--color-range": (P.synergies, "figure_style"),
        "--font-size": (P.synergies, "figure_style"),
    },
    "synergies merge": {
        None: slipc.synergies_merge,
        "--rank-by": (slipc.synergies_merge, "rank_by"),
        "--top": (slipc.synergies_merge, "top"),
        "--json": JSON,
        "--csv": (slipc.synergies_merge, "csv"),
        "--figure": (slipc.synergies_merge, "figure"),
        "--range": (slipc.synergies_merge, "figure_style"),
        "--aspect": (slipc.synergies_merge, "figure_style"),
        "--color-range": (slipc.synergies_merge, "figure_style"),
        "--font-size": (slipc.synergies_merge, "figure_style"),
    },
    "fit": {
        None: P.fit,
        "--sigma": (P.fit, "sigma"),
        "--set": LOAD,
        "--problem": PROBLEM,
        "--starts": (P.fit, "starts"),
        "--max-iterations": (P.fit, "max_iterations"),
        "--compare": (P.fit, "compare"),
        "--synthesize": (P.synthesize, "count"),
        "--truth": (P.synthesize, "truth"),
        "--observe": (P.synthesize, "observe"),
        "--noise": (P.synthesize, "noise"),
        "--spread": (P.synthesize, "spread"),
        "--seed": (P.synthesize, "seed"),
        "--out": (P.synthesize, "out"),
        "--json": JSON,
    },
    "reach": {
        None: P.reach,
        "--set": LOAD,
        "--perturb": (P.reach, "perturb"),
        "--problem": PROBLEM,
        "--samples": (P.reach, "samples"),
        "--seed": (P.reach, "seed"),
        "--figure": (P.reach, "figure"),
        "--range": (P.reach, "figure_style"),
        "--aspect": (P.reach, "figure_style"),
        "--color-range": (P.reach, "figure_style"),
        "--font-size": (P.reach, "figure_style"),
        "--csv": (P.reach, "csv"),
        # A declared model's control ranges and figure axes (docs/models.md).
        "--control-range": (slipc.DeclaredProblem.reach, "control_range"),
        "--axes": (slipc.DeclaredProblem.reach, "axes"),
        "--json": JSON,
    },
    "timelaw": {
        None: P.timelaw,
        "--set": LOAD,
        "--problem": PROBLEM,
        "--ground": (P.timelaw, "ground"),
        "--table-at": (P.timelaw, "table_at"),
        "--tolerance": (P.timelaw, "tolerance"),
        "--terrain": (P.timelaw, "terrain"),
        "--steps": (P.timelaw, "steps"),
        "--survival": (P.timelaw, "survival"),
        "--seeds": (P.timelaw, "seeds"),
        "--csv": (P.timelaw, "csv"),
        "--world-set": (P.timelaw, "world_set"),
        "--figure": (P.timelaw, "figure"),
        "--range": (P.timelaw, "figure_style"),
        "--aspect": (P.timelaw, "figure_style"),
        "--color-range": (P.timelaw, "figure_style"),
        "--font-size": (P.timelaw, "figure_style"),
        "--json": JSON,
    },
}

#: Commands without a Python twin, and why.
NO_TWIN = {"lsp": "the language server: an editor protocol over stdio, not a computation"}


def _help(*words: str) -> str:
    exe = _binary()
    if exe is None or not os.path.exists(exe):
        skip_unless_ci("no slipc binary to read the CLI's commands from (set SLIPC_BIN)")
    p = subprocess.run([exe, *words, "--help"], capture_output=True, text=True, cwd=ROOT)
    assert p.returncode == 0, p.stderr
    return p.stdout


def _commands(text: str) -> list:
    block = text.split("Commands:", 1)[1].split("Options:", 1)[0]
    return [m.group(1) for m in re.finditer(r"^  ([a-z]+)\s", block, re.M) if m.group(1) != "help"]


def _options(text: str) -> list:
    block = text.split("Options:", 1)[1]
    found = re.findall(r"^\s+(?:-[a-zA-Z], )?(--[a-z][a-z-]*)", block, re.M)
    return [o for o in found if o not in ("--help", "--version")]


def _params(fn) -> set:
    try:
        return set(inspect.signature(fn).parameters)
    except (TypeError, ValueError):
        # A compiled function: its text signature.
        sig = getattr(fn, "__text_signature__", "") or ""
        return set(re.findall(r"(\w+)\s*(?:=|,|\))", sig))


def _every_command():
    top = _commands(_help())
    out = []
    for c in top:
        out.append(c)
        t = _help(c)
        if "Commands:" in t:
            out += [f"{c} {s}" for s in _commands(t)]
    return out


def test_every_cli_command_and_option_has_a_python_twin():
    missing = []
    for cmd in _every_command():
        if cmd in NO_TWIN:
            continue
        twins = TWINS.get(cmd)
        if twins is None:
            missing.append(f"`slipc {cmd}` has no Python twin")
            continue
        assert callable(twins[None]), cmd
        for opt in _options(_help(*cmd.split())):
            twin = twins.get(opt)
            if twin is None:
                missing.append(f"`slipc {cmd} {opt}` has no Python twin")
                continue
            fn, param = twin
            if param is not None and param not in _params(fn):
                missing.append(f"`slipc {cmd} {opt}`: {fn.__qualname__} takes no `{param}`")
    assert not missing, "\n".join(missing)


def test_the_namespace_holds_only_the_package():
    for leaked in ("np", "os", "json", "sys", "Any", "Dict", "Optional", "dataclass", "operator"):
        assert not hasattr(slipc, leaked), leaked
    assert set(dir(slipc)) >= set(slipc.__all__)


def test_documents_show_their_numbers(e1):
    r = e1.check()
    text = repr(r)
    assert "condition 3" in text and "singular values" in text and "\n" in text
    html = r._repr_html_()
    assert "<table>" in html and "least horizon" in html
    sol = e1.solve({"y": "5cm"})
    assert "controls u_0" in repr(sol) and "residual" in sol._repr_html_()
    g = slipc.load(ROOT / "specs" / "e1.slip").gait(slipc.load(ROOT / "specs" / "e1.slip").gaits[0])
    assert "contact_time" in dir(g) and g.contact_time == g.to_dict()["contact_time"]
    assert "controls" in dir(g) and "name" in dir(g)


def test_units_and_overrides_are_the_clis(cli, e1):
    status, doc = cli("solve", "specs/e1.slip", "--perturb", "y=5cm")
    assert e1.solve({"y": "5cm"}).to_dict() == doc
    assert e1.solve({"y": 0.05}).to_dict() == doc
    status, doc = cli("check", "specs/e1.slip", "--set", "running.contact_speed=7.5m/s")
    spec = slipc.load(ROOT / "specs" / "e1.slip", set={"running.contact_speed": "7.5m/s"})
    assert spec.problem().check().to_dict() == doc
    m = slipc.Model(mass="80 kg", leg="97 cm")
    assert m.mass == 80.0 and abs(m.leg - 0.97) < 1e-15 and m.gravity == 9.81
    with pytest.raises(slipc.UsageError, match="mass"):
        slipc.Model(mass="80 m")
    with pytest.raises(slipc.UsageError, match="not a finite number"):
        e1.solve({"y": float("nan")})
    with pytest.raises(slipc.UsageError, match="not an apex component"):
        e1.solve({"q": 1.0})


def test_gains_are_the_clis(cli, e1):
    status, doc = cli("solve", "specs/e1.slip", "--perturb", "y=0.02", "--gains")
    assert e1.solve({"y": 0.02}, gains=True).to_dict() == doc
    status, doc = cli("check", "specs/e1.slip", "--gains")
    assert e1.check(gains=True).to_dict() == doc


def test_timelaw_is_the_clis(cli):
    p = slipc.load(ROOT / "specs" / "time_based.slip").problem()
    args = ("--ground=-5cm:6cm:1cm", "--terrain", "random:uniform:5cm:seed=7", "--steps", "4")
    status, doc = cli("timelaw", "specs/time_based.slip", *args)
    got = p.timelaw("-5cm:6cm:1cm", terrain="random:uniform:5cm:seed=7", steps=4)
    assert (got.status, got.to_dict()) == (status, doc)


def test_a_time_based_lane_change_is_the_clis(cli):
    """A two-step law along a maneuver, re-planned at every apex, from Python as from the CLI."""
    p = slipc.load(ROOT / "specs" / "time_based_lane_change.slip").problem()
    args = ("--ground=-6cm:6cm:1cm", "--terrain", "random:uniform:4cm:seed=7", "--steps", "4")
    status, doc = cli("timelaw", "specs/time_based_lane_change.slip", *args)
    got = p.timelaw("-6cm:6cm:1cm", terrain="random:uniform:4cm:seed=7", steps=4)
    assert (got.status, got.to_dict()) == (status, doc)
    assert doc["horizon"] == 2 and doc["maneuver"] is True
    assert all(s["met"] and "aim_distance" in s for s in doc["run"]["time_based"]["steps"])


def test_timelaw_figure_is_the_clis(cli, tmp_path):
    """The survival figure from Python is the CLI's, byte for byte."""
    p = slipc.load(ROOT / "specs" / "time_based.slip").problem()
    ours = tmp_path / "py.png"
    theirs = tmp_path / "cli.png"
    args = ("--ground=-6cm:6cm:2cm", "--survival", "4cm,6cm", "--seeds", "3", "--steps", "5")
    status, doc = cli("timelaw", "specs/time_based.slip", *args, "--figure", str(theirs))
    got = p.timelaw("-6cm:6cm:2cm", survival=["4cm", "6cm"], seeds=3, steps=5, figure=ours)
    assert (got.status, got.to_dict()) == (status, doc)
    assert ours.read_bytes() == theirs.read_bytes()
    # Without a survival study or a run there is nothing to draw.
    with pytest.raises(slipc.SlipcError, match="survival"):
        p.timelaw("-6cm:6cm:2cm", figure=tmp_path / "none.png")
    # The run over rough ground, leg placement beside it, is the CLI's figure too.
    ours, theirs = tmp_path / "run-py.svg", tmp_path / "run-cli.svg"
    args = ("--ground=-5cm:6cm:1cm", "--terrain", "random:uniform:5cm:seed=7", "--steps", "3")
    status, doc = cli("timelaw", "specs/time_based.slip", *args, "--figure", str(theirs))
    got = p.timelaw("-5cm:6cm:1cm", terrain="random:uniform:5cm:seed=7", steps=3, figure=ours)
    assert (got.status, got.to_dict()) == (status, doc)
    assert ours.read_bytes() == theirs.read_bytes() and b"<svg" in ours.read_bytes()


def test_robustness_reach_and_compile_are_the_clis(cli, e1):
    status, doc = cli("simulate", "specs/e1.slip", "--noise", "0.005", "--runs", "4", "--steps", "3", "--seed", "2")
    assert e1.robustness(0.005, runs=4, steps=3, seed=2).to_dict() == doc
    status, doc = cli("compile", "specs/e1.slip")
    c = e1.compile()
    assert c.to_dict() == doc and c.jacobian.shape == (len(doc["equations"]), len(doc["unknowns"]))
    assert e1.target_map().unknowns == [u["name"] for u in doc["unknowns"]]


def test_files_from_python_are_the_clis(tmp_path, cli, e1):
    import subprocess

    exe = _binary()
    a, b = tmp_path / "cli.csv", tmp_path / "py.csv"
    subprocess.run([exe, "simulate", "specs/e1.slip", "--perturb", "y=0.02", "--steps", "2", "--csv", str(a)],
                   cwd=ROOT, check=True, capture_output=True)
    run = e1.simulate({"y": 0.02}, steps=2, csv=b, figure=[tmp_path / "run.png", tmp_path / "run.svg"], trajectory=True)
    assert a.read_bytes() == b.read_bytes()
    assert (tmp_path / "run.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "<svg" in (tmp_path / "run.svg").read_text()
    assert len(run.trajectory) > 100
    with pytest.raises(slipc.UsageError, match="must end in .png, .svg or .pdf"):
        e1.simulate(figure=tmp_path / "run.jpg")
    with pytest.raises(slipc.FileError):
        e1.simulate(steps=1, csv="/nonexistent/slipc/run.csv")


def test_domain_shards_merge_into_the_clis_map(tmp_path, cli, e1):
    grid, sl = (5, 5), {"x": (-0.05, 0.05), "y": ("-5cm", "5cm")}
    status, doc = cli("domain", "specs/e1.slip", "--slice", "x=-0.05:0.05,y=-5cm:5cm", "--grid", "5x5", "--stripes", "2")
    whole = e1.domain(sl, grid, stripes=2)
    assert whole.to_dict() == doc
    parts = []
    for i in (1, 2):
        cp = tmp_path / f"s{i}.state"
        e1.domain(sl, grid, stripes=2, shard=(i, 2), checkpoint=cp)
        parts.append(cp)
    merged = slipc.domain_merge(parts, tmp_path / "all.state", csv=tmp_path / "all.csv")
    assert merged.to_dict() == doc
    resumed = e1.domain(sl, grid, stripes=2, checkpoint=tmp_path / "all.state", resume=True)
    assert resumed.to_dict() == doc
    with pytest.raises(slipc.UsageError, match="shard needs checkpoint"):
        e1.domain(sl, grid, stripes=2, shard=(1, 2))


def test_figure_options_are_the_clis(cli, e1, tmp_path):
    """``figure_style`` draws the CLI's ``--range``, ``--aspect``, ``--color-range`` and
    ``--font-size`` figures byte for byte (PNG and PDF), and refuses what the CLI refuses."""
    theirs, ours = tmp_path / "cli.pdf", tmp_path / "py.pdf"
    cli("simulate", "specs/e1.slip", "--perturb", "x=0.1,y=0.1", "--steps", "2", "--range", "y=-0.2:0.3",
        "--font-size", "18", "--figure", str(theirs))
    e1.simulate({"x": 0.1, "y": 0.1}, steps=2, figure=ours,
                figure_style={"range": {"y": (-0.2, 0.3)}, "font_size": 18})
    assert ours.read_bytes() == theirs.read_bytes() and ours.read_bytes().startswith(b"%PDF-")
    theirs, ours = tmp_path / "cli.png", tmp_path / "py.png"
    cli("domain", "specs/e1.slip", "--slice", "x=-2:2,y=-2:2", "--grid", "7x7", "--aspect", "equal",
        "--color-range", "0:20", "--figure", str(theirs))
    e1.domain({"x": (-2, 2), "y": (-2, 2)}, grid=(7, 7), figure=ours,
              figure_style={"aspect": "equal", "color_range": (0, 20)})
    assert ours.read_bytes() == theirs.read_bytes()
    for style, says in [
        ({"range": {"q": (0, 1)}}, "no axis q"),
        ({"color_range": (0, 1)}, "no colour scale"),
        ({"aspect": "square"}, "expected equal or auto"),
        ({"font_size": 1}, "from 4 to 72"),
        ({"range": {"y": (1, 0)}}, "empty"),
        ({"colour": 1}, "unknown key"),
    ]:
        with pytest.raises(slipc.UsageError, match=says):
            e1.simulate(steps=1, figure=tmp_path / "x.png", figure_style=style)
        assert not (tmp_path / "x.png").exists()
    with pytest.raises(slipc.UsageError, match="figure="):
        e1.simulate(steps=1, figure_style={"font_size": 18})


def test_timelaw_world_set_is_the_clis(cli):
    """``world_set`` is ``--world-set``: the same document, the world echoed."""
    p = slipc.load(ROOT / "specs" / "time_based.slip").problem()
    args = ("--ground=-6cm:6cm:1cm", "--survival", "2cm", "--seeds", "3", "--steps", "5")
    status, doc = cli("timelaw", "specs/time_based.slip", *args, "--world-set", "human.mass=72kg")
    got = p.timelaw("-6cm:6cm:1cm", survival=["2cm"], seeds=3, steps=5, world_set={"human.mass": "72kg"})
    assert (got.status, got.to_dict()) == (status, doc)
    assert doc["world_set"] == [{"name": "human.mass", "value": "72kg"}]
    with pytest.raises(slipc.SlipcError, match="world_set"):
        p.timelaw("-6cm:6cm:1cm", world_set={"human.mass": "72kg"})


def test_robustness_on_random_terrain_is_the_clis(cli):
    """A study whose runs each meet their own draw of the ground: the CLI's document."""
    p = slipc.load(ROOT / "specs" / "lane_change.slip").problem()
    args = ("--noise", "0", "--terrain", "random:uniform:1cm:seed=4", "--runs", "8", "--steps", "4")
    status, doc = cli("simulate", "specs/lane_change.slip", *args)
    got = p.robustness(0.0, runs=8, steps=4, terrain="random:uniform:1cm:seed=4")
    assert got.to_dict() == doc
    assert doc["terrain"] == {"kind": "drawn", "distribution": "uniform", "amplitude": 0.01, "seed": 4}
