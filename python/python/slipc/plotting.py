"""matplotlib figures of slipc's results, drawing what the CLI's ``--figure`` draws: a run's
path from above and from the side (Figs. 5, 8, 9), a domain map's sheets coloured by the
one-step distance (Figs. 7, 9), a declared model's run against time, and a synergy search's
ranking. Each function takes the result and an optional matplotlib ``Axes`` (or a sequence of
them), draws on it and returns the figure; ``result.plot()`` calls them. matplotlib is
imported only here, so ``import slipc`` does not need it.

The numbers are the results' own (the CLI's documents and arrays); nothing is computed here
but what a picture needs: which points to colour and the axis ranges.
"""

from __future__ import annotations

from typing import Any, Iterable, Optional, Sequence, Tuple

import numpy as np

#: The paper's colours, as the CLI's figures use them (``src/plot/mod.rs``).
FLIGHT = "#1f5ac8"
STANCE = "#d21e1e"
REFERENCE = "#787878"
#: Each step's ground on uneven terrain (the CLI's brown).
GROUND = "#825a32"
#: The greens of Figs. 7 and 9: brightest at one-step correction.
GREENS = ("#3cff3c", "#003c00")


def _pyplot():
    try:
        import matplotlib

        if matplotlib.get_backend().lower() not in ("agg", "module://matplotlib_inline.backend_inline"):
            # A script without a display draws off screen; a notebook keeps its own backend.
            try:
                import matplotlib.pyplot as plt  # noqa: F401
            except Exception:  # pragma: no cover - a broken GUI backend
                matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        return plt
    except ImportError as e:  # pragma: no cover - documented requirement
        raise ImportError("slipc's figures need matplotlib: pip install matplotlib") from e


def sheet_distance(m: Any, sheets: Optional[Iterable[int]] = None) -> np.ndarray:
    """Per point (ny, nx), the smallest one-step distance of its solutions on ``sheets``
    (every sheet when ``None``); NaN where the point has none there."""
    if sheets is None:
        return np.where(m.in_domain, m.distance, np.nan)
    wanted = set(sheets)
    d = np.full(m.in_domain.shape, np.nan)
    for p in m.to_dict()["points"]:
        on = [s["one_step_distance"] for s in p["solutions"] if s["sheet"] in wanted]
        if on:
            d[p["j"], p["i"]] = min(on)
    return d


def domain(
    m: Any,
    ax: Any = None,
    sheets: Optional[Iterable[int]] = None,
    color_range: Optional[Tuple[float, float]] = None,
    title: Optional[str] = None,
) -> Any:
    """A domain map as Figs. 7 and 9 show it: green by the one-step distance (brightest at
    one-step correction), white where the global search found no solution on ``sheets``,
    the reference as a cross, points with several solutions dotted. ``color_range`` fixes the
    colour scale (to compare maps), else it runs from 0 to the largest distance shown."""
    plt = _pyplot()
    from matplotlib.colors import LinearSegmentedColormap

    if ax is None:
        fig, ax = plt.subplots(figsize=(6, 5.2))
    fig = ax.figure
    d = sheet_distance(m, sheets)
    cmap = LinearSegmentedColormap.from_list("slipc", list(GREENS)).with_extremes(bad="white")
    shown = np.ma.masked_invalid(d)
    lo, hi = color_range if color_range is not None else (0.0, float(np.nanmax(d)) if np.isfinite(d).any() else 1.0)
    im = ax.imshow(shown, origin="lower", extent=m.extent, cmap=cmap, vmin=lo, vmax=hi, interpolation="nearest", aspect="auto")
    ax.plot([0], [0], marker="+", color="black", markersize=10)
    several = (m.solutions > 1) & np.isfinite(d)
    if several.any():
        jj, ii = np.nonzero(several)
        ax.plot(m.a[ii], m.b[jj], ",", color="black", alpha=0.3)
    a, b = m.axes
    ax.set_xlabel(f"Δ{a}")
    ax.set_ylabel(f"Δ{b}")
    inside = int(np.isfinite(d).sum())
    which = "every sheet" if sheets is None else "sheets " + ", ".join(str(s) for s in sheets)
    ax.set_title(title or f"domain ({which}): {inside} of {d.size} points")
    fig.colorbar(im, ax=ax, label="one-step distance |x1 - x*1|")
    return fig


def _split_phases(samples: Sequence[dict]) -> Tuple[list, list]:
    """Consecutive samples by flight and stance, each stretch joined to the next."""
    flight, stance, cur, kind = [], [], [], None
    for s in samples:
        k = "flight" if s["phase"] == "flight" else "stance"
        if kind is not None and k != kind:
            (flight if kind == "flight" else stance).append(cur)
            cur = [cur[-1]]
        kind = k
        cur.append(s["position"])
    if cur and kind is not None:
        (flight if kind == "flight" else stance).append(cur)
    return flight, stance


def run(r: Any, axes: Any = None, title: Optional[str] = None) -> Any:
    """A built-in SLIP run as Figs. 5, 8 and 9 show it: the body path from above (x–y) and
    from the side (x–z), flight blue, stance red, apexes as circles, feet as asterisks, the
    target apexes in grey. The dense path needs ``simulate(..., trajectory=True)``; without
    it the apexes are joined by straight lines. The two panels share the horizontal axis. On
    uneven ground (``simulate(terrain=…)``) the side view draws each step's ground (brown, from
    the apex before it to the apex after it) with the feet on it, as ``--figure`` does; on
    flat ground it spans the body's height (the CLI's default ``--aspect auto``)."""
    plt = _pyplot()
    if axes is None:
        fig, axes = plt.subplots(2, 1, figsize=(8, 6.4), sharex=True)
    top, side = axes
    fig = top.figure
    doc = r.to_dict()
    apexes = np.array([[s["apex"]["x"], s["apex"]["y"], s["apex"]["z"]] for s in doc["steps"]], dtype=float).reshape(-1, 3)
    start = doc["initial"]
    first = np.array([[start["x"], start["y"], start["z"]]])
    targets = np.array([[s["reference"]["x"], s["reference"]["y"], s["reference"]["z"]] for s in doc["steps"]], dtype=float).reshape(-1, 3)
    feet = np.array([s["foot"] for s in doc["steps"]], dtype=float).reshape(-1, 2)
    samples = doc.get("trajectory")
    for ax, v, name in ((top, 1, "y [m]"), (side, 2, "z [m]")):
        if samples:
            flight, stance = _split_phases(samples)
            for seg in flight:
                p = np.array(seg)
                ax.plot(p[:, 0], p[:, v], color=FLIGHT, lw=1.5)
            for seg in stance:
                p = np.array(seg)
                ax.plot(p[:, 0], p[:, v], color=STANCE, lw=2)
        else:
            path = np.vstack([first, apexes])
            ax.plot(path[:, 0], path[:, v], color=FLIGHT, lw=1.5)
        ax.plot(targets[:, 0], targets[:, v], "o", mfc="none", color=REFERENCE, label="target apexes")
        ax.plot(np.r_[first[:, 0], apexes[:, 0]], np.r_[first[:, v], apexes[:, v]], "o", color="black", ms=4)
        if v == 1:
            ax.plot(feet[:, 0], feet[:, 1], "*", color=STANCE, ms=8)
        elif any(s.get("ground") for s in doc["steps"]):
            starts = np.vstack([first, apexes])[:-1]
            for s, a, b in zip(doc["steps"], starts, apexes):
                h = float(s.get("ground", 0.0))
                ax.plot([a[0], b[0]], [h, h], color=GROUND, lw=2)
            heights = [float(s.get("ground", 0.0)) for s in doc["steps"]]
            ax.plot(feet[:, 0], heights, "*", color=STANCE, ms=8)
        ax.set_ylabel(name)
    side.set_xlabel("x [m]")
    top.set_title(title or f"{doc['problem']} ({doc['policy']}): {len(doc['steps'])} steps")
    return fig


def declared_run(r: Any, axes: Any = None, title: Optional[str] = None) -> Any:
    """A declared model's run as ``slipc simulate --figure`` draws it: one panel per section
    coordinate the run moves, against time since the run's start, the sections reached as
    circles, the gait's own sections in grey. The dense samples (``trajectory=True``) join
    them; without them the sections alone are drawn."""
    plt = _pyplot()
    names = r.coordinate_names
    sections = np.vstack([r.initial[None, :], r.sections])
    refs = np.vstack([r.initial[None, :] * np.nan, r.references])
    times = np.r_[0.0, r.start_times + r.durations]
    moving = [k for k in range(len(names)) if np.ptp(np.r_[sections[:, k], r.references[:, k]]) > 0]
    if axes is None:
        fig, axes = plt.subplots(max(len(moving), 1), 1, figsize=(8, 1.9 * max(len(moving), 1)), sharex=True, squeeze=False)
        axes = axes[:, 0]
    fig = axes[0].figure
    t = r.trajectory
    for ax, k in zip(axes, moving):
        if t is not None:
            col = t["names"].index(names[k])
            ax.plot(t["time"], t["state"][:, col], color=FLIGHT, lw=1.5)
        ax.plot(times, sections[:, k], "o", color="black", ms=4)
        ax.plot(times, refs[:, k], "o", mfc="none", color=REFERENCE)
        ax.set_ylabel(names[k])
    axes[-1].set_xlabel("time since the run's start [s]")
    axes[0].set_title(title or f"{r.problem} on {r.model} ({r.policy})")
    return fig


def search(report: Any, ax: Any = None, top: int = 20, key: str = "domain_fraction") -> Any:
    """A synergy search's ranking: the ``top`` candidates by rank, a bar each of ``key`` (the
    domain's fraction of the slice by default), laws that do not exist left out."""
    plt = _pyplot()
    if ax is None:
        fig, ax = plt.subplots(figsize=(8, 4))
    fig = ax.figure
    rows = [c for c in report.to_dict().get("candidates", []) if c.get("conditions_hold")][:top]
    values = [float(c[key]) if isinstance(c.get(key), (int, float)) else np.nan for c in rows]
    labels = [f"#{c.get('rank')}" for c in rows]
    ax.bar(range(len(rows)), values, color=FLIGHT)
    ax.set_xticks(range(len(rows)))
    ax.set_xticklabels(labels, rotation=90)
    ax.set_ylabel(key)
    ax.set_title(f"{report.to_dict().get('problem', '')}: the best {len(rows)} synergy sets")
    return fig


def png(fig: Any) -> bytes:
    """The PNG bytes of ``fig`` (for ``_repr_png_``), the figure closed after."""
    import io

    plt = _pyplot()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    return buf.getvalue()
