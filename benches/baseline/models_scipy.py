"""Independent scipy integrations of the declared models in specs/models/, to check slipc's
declared-model integrator (src/hybrid/) the way benches/baseline/slip_scipy.py checks the
built-in SLIP: adaptive DOP853 with event location at rtol 1e-13, written from the models'
physics, not from their specs.

    python3 benches/baseline/models_scipy.py --points points.json

evaluates one step at every point of a JSON list `[{"model", "params", "apex": [x, xd, y, yd,
z], "controls": [theta, phi, kc, kd]}, ...]` and prints the list with each point's `"next"`
apex added (tests/baseline_scipy.rs). Models: "damped_slip" (specs/models/damped_slip.slip:
the SLIP with a leg damper, leg force k (l - |r|) - c d|r|/dt along the leg, liftoff where it
vanishes), with params {"mass", "leg", "gravity", "damping"}.
"""
import json
import math
import sys

import numpy as np
from scipy.integrate import solve_ivp

RTOL, ATOL = 1e-13, 1e-14


def damped_slip(p, x, u):
    M, L, G, C = p["mass"], p["leg"], p["gravity"], p["damping"]
    X, XD, Y, YD, Z = x
    th, ph, kc, kd = u
    reach = L * math.cos(th)
    t_td = math.sqrt(2.0 * (Z - reach) / G)
    # Foot-relative body position at touchdown, and the foot on the ground.
    xh, yh = -L * math.sin(th) * math.cos(ph), -L * math.sin(th) * math.sin(ph)
    foot = (X + XD * t_td - xh, Y + YD * t_td - yh)
    s0 = [xh, yh, reach, XD, YD, -G * t_td]

    def force(k, s):
        r = math.sqrt(s[0] ** 2 + s[1] ** 2 + s[2] ** 2)
        rdot = (s[0] * s[3] + s[1] * s[4] + s[2] * s[5]) / r
        return k * (L - r) - C * rdot, r

    def rhs(k):
        def f(_t, s):
            fl, r = force(k, s)
            c = fl / (M * r)
            return [s[3], s[4], s[5], c * s[0], c * s[1], c * s[2] - G]
        return f

    def bottom(_t, s):
        return s[0] * s[3] + s[1] * s[4] + s[2] * s[5]
    bottom.terminal, bottom.direction = True, 1

    def liftoff(_t, s):
        return force(kd, s)[0]
    liftoff.terminal, liftoff.direction = True, -1

    a = solve_ivp(rhs(kc), (0, 2), s0, method="DOP853", events=bottom, rtol=RTOL, atol=ATOL,
                  first_step=1e-6)
    sb = a.y_events[0][0]
    b = solve_ivp(rhs(kd), (0, 2), sb, method="DOP853", events=liftoff, rtol=RTOL, atol=ATOL,
                  first_step=1e-6)
    sl = b.y_events[0][0]
    t_up = sl[5] / G
    return [foot[0] + sl[0] + sl[3] * t_up, sl[3], foot[1] + sl[1] + sl[4] * t_up, sl[4],
            sl[2] + sl[5] ** 2 / (2 * G)]


MODELS = {"damped_slip": damped_slip}


def main():
    if len(sys.argv) > 2 and sys.argv[1] == "--points":
        with open(sys.argv[2]) as f:
            pts = json.load(f)
        for p in pts:
            p["next"] = [float(v) for v in MODELS[p["model"]](p["params"], p["apex"], p["controls"])]
        print(json.dumps(pts))
        return
    print(__doc__)


if __name__ == "__main__":
    main()
