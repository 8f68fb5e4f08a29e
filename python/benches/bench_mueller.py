"""Benchmark: one `Model.mueller` call on 1,000,000 geometries of the facet model.

    python python/benches/bench_mueller.py [--n 1000000] [--repeat 7]

Draws random geometries (θi in [0°, 89°), signed θs in [-89°, 89°], φs in [0°, 360°)),
times whole calls (conversion, evaluation on all cores, the (n, 4, 4) output array), and
prints the best and median wall-clock time per geometry, and the best processor time
(all threads, user + system) per geometry, which a machine busy with other work inflates
less; then the same with the result written into an existing array (`out=`, no new
memory to fault in), and the cost of a call on one geometry.
"""

import argparse
import os
import statistics
import time

import numpy as np

import polscat

FACET = {
    "mode": "reflection",
    "component": [{"type": "facet", "n": 1.5, "slopes": {"distribution": "gaussian", "rms": 0.1}}],
}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000, help="geometries per call")
    ap.add_argument("--repeat", type=int, default=7, help="timed calls")
    args = ap.parse_args()

    model = polscat.Model.from_dict(FACET)
    rng = np.random.default_rng(2024)
    ti = rng.uniform(0.0, 89.0, args.n)
    ts = rng.uniform(-89.0, 89.0, args.n)
    ps = rng.uniform(0.0, 360.0, args.n)

    model.mueller(ti[:1000], ts[:1000], ps[:1000])  # warm up the thread pool
    per_geometry, cpu_per_geometry = [], []
    for _ in range(args.repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        m = model.mueller(ti, ts, ps)
        per_geometry.append((time.perf_counter() - t0) / args.n * 1e9)
        cpu_per_geometry.append((time.process_time() - c0) / args.n * 1e9)
        assert m.shape == (args.n, 4, 4)
        del m
    print(f"mueller, {args.n} geometries of the facet model, {os.cpu_count()} cores:")
    print(f"  wall clock: best {min(per_geometry):.1f} ns/geometry, median {statistics.median(per_geometry):.1f} ns/geometry")
    print(f"  processor time, all threads: best {min(cpu_per_geometry):.1f} ns/geometry")

    buf = np.empty((args.n, 4, 4))
    reused = []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        model.mueller(ti, ts, ps, out=buf)
        reused.append((time.perf_counter() - t0) / args.n * 1e9)
    print(f"  into an existing array (out=): best {min(reused):.1f} ns/geometry, median {statistics.median(reused):.1f} ns/geometry")

    calls = 20_000
    t0 = time.perf_counter()
    for k in range(calls):
        model.mueller(60.0, 30.0, 0.0)
    print(f"  one geometry per call: {(time.perf_counter() - t0) / calls * 1e6:.2f} µs/call")


if __name__ == "__main__":
    main()
