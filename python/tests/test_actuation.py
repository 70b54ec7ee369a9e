"""More leg actuation from Python (docs/actuation.md): an actuated problem's controls, the
Appendix B failure that `check` explains, and `problem.reach()`, which is `slipc reach --json`
key for key with the reached apexes as a numpy array."""

from __future__ import annotations

import numpy as np

import slipc

from conftest import SPECS


def test_appendix_b_check_names_the_mediolateral_block(cli):
    spec = SPECS / "one_step_actuated.slip"
    status, doc = cli("check", str(spec))
    assert status == 1
    blocks = doc["blocks"]
    assert blocks["mediolateral_rows"] == ["y", "yd"]
    assert blocks["mediolateral_columns"] == ["phi[0]"]
    assert blocks["block_diagonal"] and blocks["j_ms"] == 0.0 and blocks["j_sm"] == 0.0
    report = slipc.load(spec).problem().check()
    assert not report and report.blocks == blocks
    assert report.to_dict() == doc


def test_reach_equals_the_cli_document_and_no_one_step_lane_change(cli):
    spec = SPECS / "lane_change_in_place_actuated.slip"
    status, doc = cli("reach", str(spec), "--perturb", "y=0.1", "--samples", "400", "--seed", "3")
    assert status == 0
    got = slipc.load(spec).problem().reach({"y": 0.1}, samples=400, seed=3)
    rows, columns = got.reached, got.reached_columns
    assert got.to_dict() == doc
    assert rows.shape == (doc["in_domain"], 6 + 8)
    assert columns[:6] == ["fx", "fy", "kc", "kd", "k2", "dl"]
    displaced = rows[:, columns.index("displacement")] > 0.02
    speed = rows[:, columns.index("speed")]
    assert np.all(speed[displaced] > 0.5 * rows[displaced, columns.index("displacement")])
