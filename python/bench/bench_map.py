"""Speed of the Python binding (docs/python.md, "Speed"): the overhead of `slipc.map` over the
Rust call it makes, and whether `slipc.map_many` keeps every core busy.

    python python/bench/bench_map.py [--points 100000]

Overhead, measured two ways for one step with and without Jacobians: (1) directly, the time
of `slipc._slipc._map_overhead_probe`, which does everything `slipc.map` does (the call, the
argument conversions, the new output arrays) except the evaluation; (2) as a cross-check, a
`slipc.map` call from Python minus the same library call in a Rust loop
(`slipc._slipc._time_rust_map`), which on a loaded machine is noisier than the overhead. Parallelism: `map_many` on
`--points` rows, wall time against the process's CPU time (CPU / wall ~ the cores used on
an idle machine) and the CPU time of each thread (the work split over the pool's threads).
A benchmark, not a test: numbers depend on the machine and its load.
"""

from __future__ import annotations

import argparse
import os
import time
import timeit

import numpy as np

import slipc
from slipc import _slipc

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def thread_cpu() -> dict:
    """User CPU seconds of each thread of this process (Linux /proc; empty elsewhere)."""
    out = {}
    try:
        tick = os.sysconf("SC_CLK_TCK")
        for t in os.listdir("/proc/self/task"):
            with open(f"/proc/self/task/{t}/stat") as f:
                out[t] = int(f.read().rsplit(")", 1)[1].split()[11]) / tick
    except OSError:
        pass
    return out


def per_call(f, number: int, repeat: int = 7) -> float:
    return min(timeit.repeat(f, number=number, repeat=repeat)) / number


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=100_000)
    ap.add_argument("--number", type=int, default=20_000)
    a = ap.parse_args()

    problem = slipc.load(os.path.join(ROOT, "specs", "e1.slip")).problem()
    sol = problem.solve({})
    x0 = sol.apexes[0].copy()
    u1 = sol.controls[:1].copy()  # one step: the smallest Rust call, where overhead shows most

    print(f"slipc {slipc.__version__}, {os.cpu_count()} cores")
    for jac in (False, True):
        probe = per_call(lambda: _slipc._map_overhead_probe(x0, u1, jacobian=jac), 20 * a.number)
        py = per_call(lambda: slipc.map(x0, u1, jacobian=jac), a.number)
        rust = min(_slipc._time_rust_map(x0, u1, jacobian=jac, repeat=a.number) for _ in range(7))
        print(
            f"map, 1 step, jacobian={jac!s:5}: overhead {probe * 1e6:6.3f} us "
            f"(cross-check: Python call {py * 1e6:8.3f} us - Rust call {rust * 1e6:8.3f} us = {(py - rust) * 1e6:6.3f} us)"
        )
    probe = per_call(lambda: _slipc._map_overhead_probe(x0.tolist(), u1.tolist(), jacobian=True), 20 * a.number)
    print(f"map with lists instead of arrays, jacobian=True : overhead {probe * 1e6:6.3f} us")

    n = a.points
    rng = np.random.default_rng(0)
    xs = x0 + rng.normal(scale=[0, 0.05, 0.02, 0.05, 0.002], size=(n, 5))
    us = np.tile(sol.controls.reshape(1, -1), (n, 1))
    slipc.map_many(xs[:1000], us[:1000])  # warm the thread pool
    before = thread_cpu()
    w0, c0 = time.perf_counter(), time.process_time()
    out = slipc.map_many(xs, us, on_error="nan")
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    after = thread_cpu()
    busy = sorted((after[t] - before.get(t, 0.0) for t in after), reverse=True)
    ok = int(np.isfinite(out[:, 0]).sum())
    print(
        f"map_many, {n} points x 2 steps: wall {wall:.3f} s, CPU {cpu:.3f} s, CPU/wall {cpu / wall:.2f} "
        f"({wall / n * 1e6:.2f} us per point; {ok} in the domain; {_slipc._threads()} threads in the pool)"
    )
    if busy:
        print("  CPU seconds of the busiest threads: " + ", ".join(f"{b:.2f}" for b in busy[:4]))


if __name__ == "__main__":
    main()
