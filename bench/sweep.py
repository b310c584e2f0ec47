"""Benchmark: sweeps at scale, every ratio measured in the same run.

1. A 200-case sweep (seeded draws of current speed and direction and noise seeds over the
   open-water docking, 600 s limit) on the local process pool with all cores (target < 60 s
   on the 2-core machine), and the same cases on one worker (target: 2 workers >= 1.8x).
2. The same cases on a Dask LocalCluster with as many single-threaded workers, its start-up
   included (target: within 20 % of the process pool).
3. A 1000-case sweep of short cases (100 s limit): each worker's peak RSS at its first and
   at its last case (target: flat).

Timings depend on what else the machine runs: compare the ratios, not the seconds.  Each
row also holds the case's CPU seconds, which do not grow with the machine's load: their sum
over the cores is the wall time the sweep takes on idle cores (printed as such, derived),
and CPU over wall x workers is the share of the cores the workers actually got.
Run: make bench  (or .venv/bin/python bench/sweep.py [--cases 200] [--memory-cases 1000])
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import pandas as pd
import yaml

from ship_gnc_bringup.sweep import run_case_direct, run_sweep
from ship_gnc_bringup.sweep_study import load_study


def study(directory: Path, draws: int, time_limit_s: float) -> object:
    """Seeded random cases over the open-water docking (50 m, 50 m, 50 deg)."""
    path = directory / f"bench_{draws}_{time_limit_s:g}.yaml"
    path.write_text(yaml.safe_dump({"sweep": {
        "name": f"bench_{draws}", "scenario": "open_water_step", "base": {"limits": {"time_s": time_limit_s}},
        "random": {"draws": draws, "seed": 11, "axes": {
            "current_speed_mps": {"uniform": [0.0, 0.6]}, "current_toward_deg": {"uniform": [0.0, 360.0]},
            "noise_seed": {"integers": [0, 10_000]}}}}}, sort_keys=False))
    return load_study(path)


def timed(cases, out: Path, **options) -> tuple[float, pd.DataFrame]:
    """Wall seconds of one sweep (executor start-up included) and its table."""
    started = time.perf_counter()
    done = run_sweep(cases, out, run_case_direct, **options)
    wall = time.perf_counter() - started
    assert done.ran == done.total, (done.ran, done.total)
    return wall, pd.read_csv(done.table)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--cases", type=int, default=200)
    parser.add_argument("--memory-cases", type=int, default=1000)
    args = parser.parse_args()
    cores = len(os.sched_getaffinity(0))
    with tempfile.TemporaryDirectory(prefix="ship_gnc_bench_sweep_") as tmp:
        tmp = Path(tmp)
        cases = study(tmp, args.cases, 600.0)
        pool_s, table = timed(cases, tmp / "pool", workers=cores)
        one_s, _ = timed(cases, tmp / "one", workers=1)
        dask_s, dask_table = timed(cases, tmp / "dask", workers=cores, dask="local")
        load = os.getloadavg()[0]
        outcomes = ", ".join(f"{k} {v}" for k, v in table["outcome"].value_counts().items())
        print(f"{args.cases} direct cases (open water, 600 s limit; {outcomes}; case median "
              f"{table['wall_s'].median():.2f} s):")
        print(f"  process pool, {cores} workers: {pool_s:.1f} s = {args.cases / pool_s:.1f} cases/s"
              f"  (target < 60 s for 200: {'met' if pool_s * 200 / args.cases < 60 else 'NOT met'})")
        cpu = table["cpu_s"].sum()
        print(f"  CPU: median {table['cpu_s'].median():.3f} s a case, {cpu:.1f} s in all = {cpu / cores:.1f} s on "
              f"{cores} idle cores (derived); the workers got {cpu / (pool_s * cores):.0%} of {cores} cores "
              f"(1-min load average at the end: {load:.1f})")
        speedup = one_s / pool_s
        print(f"  one worker (in process): {one_s:.1f} s; {cores} workers are {speedup:.2f}x faster"
              f"  (target >= 1.8x: {'met' if speedup >= 1.8 else 'NOT met'})")
        ratio = dask_s / pool_s
        print(f"  Dask LocalCluster, {cores} workers x 1 thread, start-up included: {dask_s:.1f} s = "
              f"{ratio:.2f} x the pool  (target within 20 %: {'met' if abs(ratio - 1) <= 0.2 else 'NOT met'})")
        same = table.sort_values("index")["outcome"].tolist() == dask_table.sort_values("index")["outcome"].tolist()
        print(f"  same outcomes on both executors: {same}")
        memory = study(tmp, args.memory_cases, 100.0)
        memory_s, rows = timed(memory, tmp / "memory", workers=cores)
        print(f"{args.memory_cases} short cases (100 s limit) on {cores} workers in {memory_s:.1f} s "
              f"(CPU {rows['cpu_s'].sum():.0f} s); "
              "peak RSS per worker, first case -> last case:")
        for pid, group in rows.sort_values("worker_cases").groupby("worker_pid"):
            first, last = group.iloc[0], group.iloc[-1]
            growth = last["worker_peak_rss_mb"] / first["worker_peak_rss_mb"] - 1.0
            print(f"  worker {pid}: {int(last['worker_cases'])} cases, {first['worker_peak_rss_mb']:.1f} MB -> "
                  f"{last['worker_peak_rss_mb']:.1f} MB ({100 * growth:+.1f} %); current RSS "
                  f"{first['worker_rss_mb']:.1f} -> {last['worker_rss_mb']:.1f} MB")


if __name__ == "__main__":
    main()
