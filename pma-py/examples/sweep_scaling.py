"""Wall time of a 16-point sweep in-process on 1 and 2 threads and on a
2-worker dask LocalCluster, against one `pma-host-sim run` of the same journey.

    python pma-py/examples/sweep_scaling.py [--cli target/release/pma-host-sim] [--track T] [--repeat N]

Prints one line per configuration: wall time, points per second, the speed-up
against 1 thread, and the per-point overhead (sweep wall time per point minus
the mean simulation time `wall_s` the runs report themselves); and the CLI
run's process wall time and its own `wall_s`. The best of `--repeat` rounds is
kept (the machine may be shared: the 1-minute load average is printed).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import tempfile
import time

import pma

GRID = {"battery_capacity_ah": [60.0, 90.0, 120.0, 150.0], "soc_target": [0.5, 0.55, 0.6, 0.65]}


def timed(f):
    t0, c0 = time.perf_counter(), time.process_time()
    out = f()
    return time.perf_counter() - t0, out, time.process_time() - c0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--cli", default=os.path.join("target", "release", "pma-host-sim"))
    ap.add_argument("--track", default=pma.DEFAULT_TRACK)
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args()
    n = len(GRID["battery_capacity_ah"]) * len(GRID["soc_target"])
    print(f"{n}-point sweep on {args.track}, dt {pma.DEFAULT_DT_S} s; load average {os.getloadavg()[0]:.1f}")

    with tempfile.TemporaryDirectory() as d:
        best = None
        for _ in range(args.repeat):
            path = os.path.join(d, "run.json")
            cpu0 = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime
            wall, _, _ = timed(lambda: subprocess.run(
                [args.cli, "run", "--strategy", "pma", "--track", args.track, "--json", path],
                check=True, capture_output=True))
            cpu = resource.getrusage(resource.RUSAGE_CHILDREN).ru_utime - cpu0
            own = json.load(open(path))["wall_s"]
            best = min(best or (wall, own, cpu), (wall, own, cpu))
        print(f"one CLI run: {best[0]:.3f} s process wall, {best[1]:.3f} s simulation (wall_s), "
              f"{best[2]:.3f} s user CPU")

    def report(label, f, base=None):
        best = None
        for _ in range(args.repeat):
            r = timed(f)
            best = min(best or r, r, key=lambda x: x[0])
        wall, df, cpu = best
        assert df["error"].isna().all(), df["error"].dropna().tolist()
        sim = df["wall_s"].mean()
        speedup = "" if base is None else f", ×{base / wall:.2f} vs 1 thread"
        print(f"{label:<28} {wall:7.2f} s  {n / wall:5.2f} points/s{speedup}; "
              f"per point {wall / n:.3f} s (runs' own wall_s {sim:.3f} s, "
              f"this process's CPU {cpu / n:.3f} s)")
        return wall

    t1 = report("in-process, 1 thread", lambda: pma.sweep(GRID, track=args.track, threads=1, progress=False))
    report("in-process, 2 threads", lambda: pma.sweep(GRID, track=args.track, threads=2, progress=False), t1)
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, dashboard_address=None) as cluster, Client(cluster) as c:
        c.run(lambda: __import__("pma"))  # import on the workers before timing
        report("dask LocalCluster, 2 workers", lambda: pma.sweep(GRID, track=args.track, client=c, progress=False), t1)


if __name__ == "__main__":
    main()
