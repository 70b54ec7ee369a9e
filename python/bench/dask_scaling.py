"""Scaling of domain maps and synergy searches over a local Dask cluster (issue 33;
docs/python.md, "On a cluster"): the same study in one process, then on 1 and 2 workers of a
``LocalCluster`` (one thread each, every task ``threads=1``) for several shard sizes; prints
the speed-up of 2 workers over 1 and the overhead per shard.

    python python/bench/dask_scaling.py [--grid 61] [--stripes 8] [--sizes 1,2,4]
                                        [--synergy-grid 7] [--synergy-sizes 4,8,28] [--repeat 2]

The overhead per shard is ``(CPU(1 worker) - CPU(one process)) / shards``, in CPU time
(the workers' and this process's), which the machine's other work does not change: what a
shard costs beyond its share of the work (the task's dispatch, the state's bytes there and back, for a
domain shard the coarse map that every shard computes to seed its stripes again, for a
synergy shard the spec lowered once more), all on one worker so that nothing runs in
parallel. Every sharded result is checked to equal the one-process result byte for byte. A
benchmark, not a test: numbers depend on the machine and its load (printed).
"""

from __future__ import annotations

import argparse
import os
import time

import slipc

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


REPEAT = 2


def timed(f, client=None):
    """The least wall time of REPEAT calls (a shared machine's other work only adds time) and
    the CPU time of the call that took it: this process's, plus every worker's with a
    ``client`` (CPU time does not grow with the other work on the machine)."""
    best, cpu, out = float("inf"), 0.0, None
    for _ in range(REPEAT):
        c0 = time.process_time() + (sum(client.run(time.process_time).values()) if client else 0.0)
        t = time.perf_counter()
        out = f()
        wall = time.perf_counter() - t
        c1 = time.process_time() + (sum(client.run(time.process_time).values()) if client else 0.0)
        if wall < best:
            best, cpu = wall, c1 - c0
    return best, cpu, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--grid", type=int, default=61, help="points per axis of the E1 domain map (x, y = -4..4)")
    ap.add_argument("--stripes", type=int, default=8)
    ap.add_argument("--sizes", default="1,2,4", help="stripes per shard to try")
    ap.add_argument("--synergy-grid", type=int, default=7, help="points per axis of each candidate's map")
    ap.add_argument("--synergy-sizes", default="4,8,28", help="candidates per shard to try")
    ap.add_argument("--repeat", type=int, default=2, help="calls per measurement; the least time is kept")
    a = ap.parse_args()
    global REPEAT
    REPEAT = a.repeat

    from distributed import Client, LocalCluster

    print(f"load average before: {os.getloadavg()[0]:.2f} ({os.cpu_count()} cores)")
    e1 = slipc.load(os.path.join(ROOT, "specs", "e1.slip")).problem()
    search = slipc.load(os.path.join(ROOT, "specs", "synergy_search.slip")).problem()
    sl = {"x": (-4.0, 4.0), "y": (-4.0, 4.0)}
    grid = (a.grid, a.grid)
    sgrid = (a.synergy_grid, a.synergy_grid)
    t_dom, c_dom, one = timed(lambda: e1.domain(slice=sl, grid=grid, stripes=a.stripes, threads=1))
    t_syn, c_syn, one_s = timed(lambda: search.synergies(slice=sl, grid=sgrid, threads=1))
    print(f"one process, 1 thread: domain {a.grid}x{a.grid}, {a.stripes} stripes: {t_dom:.2f} s wall, {c_dom:.2f} s CPU; "
          f"synergies, 56 candidates with {a.synergy_grid}x{a.synergy_grid} maps: {t_syn:.2f} s wall, {c_syn:.2f} s CPU")

    rows = []
    for workers in (1, 2):
        cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0",
                               silence_logs=40)
        client = Client(cluster)
        ex = client.get_executor()
        # Warm-up: each worker imports slipc and lowers both specs once (kept per process).
        e1.domain(slice=sl, grid=(9, 9), stripes=workers, executor=ex, shard_size=1, threads=1)
        search.synergies(executor=ex, shard_size=28, threads=1)
        for s in [int(x) for x in a.sizes.split(",")]:
            t, c, m = timed(lambda: e1.domain(slice=sl, grid=grid, stripes=a.stripes, threads=1, executor=ex, shard_size=s), client)
            assert m._text == one._text, "the sharded map differs from one process's"
            rows.append(("domain", s, -(-a.stripes // s), workers, t, c))
        for s in [int(x) for x in a.synergy_sizes.split(",")]:
            t, c, r = timed(lambda: search.synergies(slice=sl, grid=sgrid, threads=1, executor=ex, shard_size=s), client)
            assert r.to_dict() == one_s.to_dict(), "the sharded search differs from one process's"
            rows.append(("synergies", s, -(-56 // s), workers, t, c))
        client.close()
        cluster.close()

    print()
    print("| study | shard size | shards | wall, 1 worker | wall, 2 workers | speed-up 2/1 | CPU, 1 worker | CPU overhead per shard |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for study, base in (("domain", c_dom), ("synergies", c_syn)):
        for s in sorted({r[1] for r in rows if r[0] == study}):
            one_w = next(r for r in rows if r[0] == study and r[1] == s and r[3] == 1)
            two_w = next(r for r in rows if r[0] == study and r[1] == s and r[3] == 2)
            n = one_w[2]
            unit = "stripes" if study == "domain" else "candidates"
            print(f"| {study} | {s} {unit} | {n} | {one_w[4]:.2f} s | {two_w[4]:.2f} s | {one_w[4] / two_w[4]:.2f} | "
                  f"{one_w[5]:.2f} s | {1000 * (one_w[5] - base) / n:.0f} ms |")
    print(f"\nload average after: {os.getloadavg()[0]:.2f}; every sharded result equals the one-process one byte for byte")


if __name__ == "__main__":
    main()
