"""`examples/fig7.py` reproduces Fig. 7 with matplotlib (Agg): run on a coarse grid, it writes
the figure, and its map shows what the paper's does (points with several solutions, a
darkest shade near the caption's 17.33)."""

from __future__ import annotations

import importlib.util
import sys

import numpy as np
import pytest

from conftest import ROOT, importorskip_unless_ci

importorskip_unless_ci("matplotlib")


def test_fig7_example_draws_the_figure(tmp_path, capsys):
    spec = importlib.util.spec_from_file_location("fig7", ROOT / "examples" / "fig7.py")
    fig7 = importlib.util.module_from_spec(spec)
    sys.modules["fig7"] = fig7
    spec.loader.exec_module(fig7)
    out = tmp_path / "fig7.png"
    m = fig7.main(["--grid", "41", "--out", str(out)])
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 10_000
    assert "wrote" in capsys.readouterr().out
    # Sheets 1 and 3 (the tongue and the annulus): the holes stay white, the darkest green
    # is the caption's 17.33.
    d = fig7.drawn_distance(m, fig7.FIG7_SHEETS)
    assert 0 < int(np.isfinite(d).sum()) < 41 * 41
    assert m.summary["multiple"] > 0
    assert 15 < np.nanmax(d) < 20
