"""An independent SLIP return map in scipy, to check slipc's numbers and to time the usual
way of computing them (adaptive DOP853 with event location, Jacobians by central differences).

    pip install scipy numpy
    cargo build --release
    python3 benches/baseline/slip_scipy.py

It evaluates r_1 at the sprinter point and at a lateral point, compares apexes and Jacobians
with `slipc map --json`, and times both.

    python3 benches/baseline/slip_scipy.py --points points.json

evaluates r_1 at every point of a JSON list `[{"name", "apex": [x, xd, y, yd, z],
"controls": [theta, phi, kc, kd]}, ...]` (sprinter model, linear spring) and prints the list
with each point's `"next"` apex added, for tests that compare slipc with an independent
integration far from the reference (tests/baseline_scipy.rs).
"""
import json
import math
import subprocess
import sys
import time

import numpy as np
from scipy.integrate import solve_ivp

M, L, G = 72.7, 0.97, 9.81
RTOL, ATOL = 1e-13, 1e-14


def r1(x, u):
    """One apex-to-apex step (paper section 2.1): analytic flight, eq. (6) in stance."""
    X, XD, Y, YD, Z = x
    th, ph, kc, kd = u
    reach = L * math.cos(th)
    t_td = math.sqrt(2.0 * (Z - reach) / G)
    xh, yh = -L * math.sin(th) * math.cos(ph), -L * math.sin(th) * math.sin(ph)
    foot = (X + XD * t_td - xh, Y + YD * t_td - yh)
    s0 = [xh, yh, reach, XD, YD, -G * t_td]

    def rhs(k):
        def f(_t, s):
            r = math.sqrt(s[0] ** 2 + s[1] ** 2 + s[2] ** 2)
            c = k * (L - r) / (M * r)
            return [s[3], s[4], s[5], c * s[0], c * s[1], c * s[2] - G]
        return f

    def bottom(_t, s):
        return s[0] * s[3] + s[1] * s[4] + s[2] * s[5]
    bottom.terminal, bottom.direction = True, 1

    def liftoff(_t, s):
        return s[0] ** 2 + s[1] ** 2 + s[2] ** 2 - L * L
    liftoff.terminal, liftoff.direction = True, 1

    # A short first step: near a grazing touchdown or a collapsing leg the default one is too
    # coarse for rtol 1e-13.
    a = solve_ivp(rhs(kc), (0, 2), s0, method="DOP853", events=bottom, rtol=RTOL, atol=ATOL,
                  first_step=1e-6)
    sb = a.y_events[0][0]
    b = solve_ivp(rhs(kd), (0, 2), sb, method="DOP853", events=liftoff, rtol=RTOL, atol=ATOL,
                  first_step=1e-6)
    sl = b.y_events[0][0]
    t_up = sl[5] / G
    return np.array([foot[0] + sl[0] + sl[3] * t_up, sl[3], foot[1] + sl[1] + sl[4] * t_up, sl[4],
                     sl[2] + sl[5] ** 2 / (2 * G)])


def jacobian(x, u):
    """Central differences with steps scaled to each input (k relative)."""
    p = np.concatenate([x, u])
    cols = []
    for i in range(9):
        h = 1e-5 * (p[i] if i >= 7 else 1.0)
        a, b = p.copy(), p.copy()
        a[i] += h
        b[i] -= h
        cols.append((r1(a[:5], a[5:]) - r1(b[:5], b[5:])) / (2 * h))
    return np.array(cols).T


def slipc(x, u, exe):
    out = subprocess.run([exe, "map", "--apex", ",".join(repr(float(v)) for v in x),
                          "--controls", ",".join(repr(float(v)) for v in u), "--json"],
                         capture_output=True, text=True, check=True).stdout
    d = json.loads(out)
    ap = d["apexes"][1]
    return (np.array([ap[k] for k in ("x", "xd", "y", "yd", "z")]),
            np.hstack([np.array(d["jacobian"]["apex"]), np.array(d["jacobian"]["controls"])]))


def evaluate_points(path):
    with open(path) as f:
        pts = json.load(f)
    for p in pts:
        p["next"] = [float(v) for v in r1(np.array(p["apex"]), np.array(p["controls"]))]
    print(json.dumps(pts))


def main():
    if len(sys.argv) > 2 and sys.argv[1] == "--points":
        evaluate_points(sys.argv[2])
        return
    exe = sys.argv[1] if len(sys.argv) > 1 else "target/release/slipc"
    points = {
        "sprinter": ([0.0, 8.22, 0.0, 0.0, 0.886], [math.radians(27.34), 0.0, 18770.0, 18770.0]),
        "lateral": ([0.1, 7.9, -0.05, 0.3, 0.9], [math.radians(26.0), math.radians(4.0), 18000.0, 19500.0]),
    }
    for name, (x, u) in points.items():
        x, u = np.array(x), np.array(u)
        ours, jac = slipc(x, u, exe)
        theirs = r1(x, u)
        j = jacobian(x, u)
        scale = np.ones(9)
        scale[7:] = u[2:]
        rel = np.abs(jac - j) * scale / np.maximum(np.abs(j) * scale, 1e-3 * np.abs(j * scale).max(axis=1, keepdims=True))
        print(f"{name}: max |apex difference| = {np.abs(ours - theirs).max():.2e}, "
              f"max relative Jacobian difference = {rel.max():.2e}")
    x, u = points["sprinter"]
    n = 200
    t = time.perf_counter()
    for _ in range(n):
        r1(x, u)
    value = (time.perf_counter() - t) / n
    t = time.perf_counter()
    for _ in range(5):
        jacobian(np.array(x), np.array(u))
    jac = (time.perf_counter() - t) / 5
    print(f"scipy DOP853 (rtol {RTOL:g}): r1 value {value * 1e6:.0f} us, 5x9 Jacobian by central differences {jac * 1e6:.0f} us")
    print("compare: cargo bench --bench return_map")


if __name__ == "__main__":
    main()
