"""Fig. 7 of the paper from Python: the domain of the E1 two-step deadbeat law on the x-y slice
of initial apexes (its sheets 1 and 3, the tongue and the annulus), white outside, green by the
distance from one-step correction (brightest: corrected in one step), the reference marked — the
figure `slipc domain specs/e1.slip --slice x=-4:4,y=-4:4 --grid 201x201 --sheets 1,3 --figure
fig7.png` draws, here with matplotlib from numpy arrays.

    python examples/fig7.py [--grid 201] [--out fig7.png] [--spec specs/e1.slip]

Needs `pip install ./python matplotlib`. The tests run it on a coarse grid (Agg backend, no
display needed).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import LinearSegmentedColormap  # noqa: E402

import slipc  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


FIG7_SHEETS = (1, 3)


def drawn_distance(m: slipc.DomainMap, sheets) -> np.ndarray:
    """Per point (ny, nx), the smallest one-step distance of its solutions on `sheets`; NaN
    where none is."""
    d = np.full(m.in_domain.shape, np.nan)
    for p in m.to_dict()["points"]:
        on = [s["one_step_distance"] for s in p["solutions"] if s["sheet"] in sheets]
        if on:
            d[p["j"], p["i"]] = min(on)
    return d


def main(argv=None) -> slipc.DomainMap:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grid", type=int, default=201, help="points per axis (default 201, as in the paper)")
    ap.add_argument("--out", default="fig7.png", help="the figure (.png, .svg, .pdf)")
    ap.add_argument("--spec", default=str(ROOT / "specs" / "e1.slip"))
    ap.add_argument("--progress", action="store_true", help="show progress on stderr")
    a = ap.parse_args(argv)

    problem = slipc.load(a.spec).problem()
    m = problem.domain(slice={"x": (-4, 4), "y": (-4, 4)}, grid=(a.grid, a.grid), progress=a.progress)

    # Fig. 7 is sheets 1 (the tongue) and 3 (the annulus): docs/domain.md, "Sheets". Brightest
    # green at one-step correction, darkest at the largest distance; white where neither solves.
    distance = drawn_distance(m, FIG7_SHEETS)
    greens = LinearSegmentedColormap.from_list("slipc", ["#3cff3c", "#003c00"]).with_extremes(bad="white")
    shown = np.ma.masked_invalid(distance)
    fig, ax = plt.subplots(figsize=(6, 5.2))
    im = ax.imshow(shown, origin="lower", extent=m.extent, cmap=greens, vmin=0.0, interpolation="nearest")
    ax.plot([0], [0], marker="+", color="black", markersize=10)
    several = m.solutions > 1
    several &= np.isfinite(distance)
    if several.any():
        jj, ii = np.nonzero(several)
        ax.plot(m.a[ii], m.b[jj], ",", color="black", alpha=0.3)
    ax.set_xlabel("x - x* (m)")
    ax.set_ylabel("y - y* (m)")
    inside = int(np.isfinite(distance).sum())
    ax.set_title(f"{problem.name}: domain of the two-step law (sheets 1, 3), {inside} of {m.in_domain.size} points")
    fig.colorbar(im, ax=ax, label="one-step distance |x1 - x*1|")
    fig.tight_layout()
    fig.savefig(a.out, dpi=120)
    plt.close(fig)
    print(f"wrote {a.out}: {inside} points on sheets 1 and 3, "
          f"{m.summary['multiple']} with more than one solution, "
          f"largest one-step distance {np.nanmax(distance):.2f}")
    return m


if __name__ == "__main__":
    main()
