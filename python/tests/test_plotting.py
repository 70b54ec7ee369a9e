"""`run.plot()` draws what `slipc simulate --figure` draws over uneven ground: each step's
ground under the side view at the height the run's document gives, the feet on it; on flat
ground no ground line (the side view spans the body, the CLI's default aspect)."""

from __future__ import annotations

import slipc

from conftest import ROOT, importorskip_unless_ci

importorskip_unless_ci("matplotlib")


def test_a_run_over_terrain_draws_each_steps_ground():
    import matplotlib

    matplotlib.use("Agg")
    from slipc.plotting import GROUND, STANCE

    p = slipc.load(ROOT / "specs" / "e1.slip").problem()
    r = p.simulate({"y": 0.02}, steps=3, trajectory=True, terrain="random:uniform:1cm:seed=2")
    doc = r.to_dict()
    assert doc["completed"]
    side = r.plot().axes[1]
    grounds = [line for line in side.lines if line.get_color() == GROUND]
    assert len(grounds) == 3
    for line, step in zip(grounds, doc["steps"]):
        assert list(line.get_ydata()) == [step["ground"], step["ground"]]
    (feet,) = [line for line in side.lines if line.get_color() == STANCE and line.get_marker() == "*"]
    assert list(feet.get_ydata()) == [s["ground"] for s in doc["steps"]]
    flat = p.simulate({"y": 0.02}, steps=2, trajectory=True).plot().axes[1]
    assert not [line for line in flat.lines if line.get_color() == GROUND]
