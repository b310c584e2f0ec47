"""Benchmark: sweeps at scale, every ratio measured in the same run.

1. A 200-case sweep (``run_sweep``: seeded draws of current speed and direction and noise
   seeds over the open-water docking, 600 s limit, table and all) on the local process pool
   with all cores (target < 60 s on the 2-core machine).
2. 100 such cases in chunks, each chunk run in turn by one worker (this process), by a
   process pool of all cores and by a Dask LocalCluster of as many single-threaded workers
   (both started once, warmed up on two cases, their start-up timed apart), the order
   rotating from chunk to chunk, so load that comes and goes on a shared machine falls on all
   three alike (targets: the pool >= 1.8x one worker; Dask within 20 % of the pool).
3. A 1000-case sweep of short cases (100 s limit): each worker's peak RSS after its first
   and after its last case (target: flat).

Each row holds the case's CPU seconds, which do not grow with the machine's load: their
sum over the cores is the wall time on idle cores (printed as such, derived), and CPU over
wall x workers is the share of the cores the workers got.
Run: make bench  (or .venv/bin/python bench/sweep.py; 0 skips a part: [--cases 200] [--ratio-cases 100] [--chunk 20]
     [--memory-cases 1000])
"""

from __future__ import annotations

import os

# One BLAS thread in every process of the comparison, this one ("one worker") included, set
# before numpy is first imported: OpenBLAS starts a thread per core by default, and two
# workers' spinning BLAS threads on two cores made the pool slower than one worker (0.91x)
# while Dask, whose nanny sets these, scaled (1.87x).
for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_name, "1")

import argparse  # noqa: E402
import logging  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402
from pathlib import Path  # noqa: E402

import pandas as pd  # noqa: E402
import yaml  # noqa: E402

from ship_gnc_sim.sweep import _start_fork_server, run_case_direct, run_sweep  # noqa: E402
from ship_gnc_sim.sweep_study import load_study  # noqa: E402


def study(directory: Path, draws: int, time_limit_s: float, seed: int = 11):
    """Seeded random cases over the open-water docking (50 m, 50 m, 50 deg)."""
    path = directory / f"bench_{draws}_{time_limit_s:g}_{seed}.yaml"
    path.write_text(yaml.safe_dump({"sweep": {
        "name": f"bench_{draws}", "scenario": "open_water_step", "base": {"limits": {"time_s": time_limit_s}},
        "random": {"draws": draws, "seed": seed, "axes": {
            "current_speed_mps": {"uniform": [0.0, 0.6]}, "current_toward_deg": {"uniform": [0.0, 360.0]},
            "noise_seed": {"integers": [0, 10_000]}}}}}, sort_keys=False))
    return load_study(path)


def timed_sweep(cases, out: Path, **options) -> tuple[float, pd.DataFrame]:
    """Wall seconds of one whole sweep (executor start-up included) and its table."""
    started = time.perf_counter()
    done = run_sweep(cases, out, run_case_direct, **options)
    wall = time.perf_counter() - started
    assert done.ran == done.total, (done.ran, done.total)
    return wall, pd.read_csv(done.table)


def executor_ratios(cases, chunk: int, workers: int) -> dict[str, float]:
    """Wall seconds of the same chunks on one worker, the pool and Dask, interleaved."""
    from distributed import Client, LocalCluster

    context = _start_fork_server()  # the pool run_sweep uses (single-threaded BLAS in its workers)
    warm = cases[:workers]
    started = time.perf_counter()
    # each worker runs a case as it starts, so no chunk meets a cold worker (one may take both warm-ups)
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=context, initializer=run_case_direct,
                               initargs=(warm[0],))
    list(pool.map(run_case_direct, warm))
    pool_start = time.perf_counter() - started
    started = time.perf_counter()
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.ERROR)
    client = Client(cluster)
    client.run(run_case_direct, warm[0])  # on every worker, as the pool's initializer: none stays cold
    client.gather(client.map(run_case_direct, warm, pure=False))
    dask_start = time.perf_counter() - started
    run_case_direct(warm[0])  # this process too
    runs = {
        "one": lambda part: [run_case_direct(c) for c in part],
        "pool": lambda part: list(pool.map(run_case_direct, part)),
        "dask": lambda part: client.gather(client.map(run_case_direct, part, pure=False)),
    }
    totals = dict.fromkeys(runs, 0.0)
    outcomes: dict[str, list] = {name: [] for name in runs}
    order = list(runs)
    try:
        for number, first in enumerate(range(0, len(cases), chunk)):
            part = cases[first:first + chunk]
            for name in order[number % 3:] + order[:number % 3]:
                t0 = time.perf_counter()
                rows = runs[name](part)
                totals[name] += time.perf_counter() - t0
                outcomes[name] += [(r["index"], r["outcome"]) for r in rows]
    finally:
        client.close()
        cluster.close()
        pool.shutdown()
    same = sorted(outcomes["one"]) == sorted(outcomes["pool"]) == sorted(outcomes["dask"])
    return {**totals, "pool_start": pool_start, "dask_start": dask_start, "same": same}


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--cases", type=int, default=200)
    parser.add_argument("--ratio-cases", type=int, default=100, help="cases of the interleaved comparison")
    parser.add_argument("--chunk", type=int, default=20)
    parser.add_argument("--memory-cases", type=int, default=1000)
    args = parser.parse_args()
    cores = len(os.sched_getaffinity(0))
    with tempfile.TemporaryDirectory(prefix="ship_gnc_bench_sweep_") as tmp:
        tmp = Path(tmp)
        if args.cases:
            cases = study(tmp, args.cases, 600.0)
            load_before = os.getloadavg()[0]
            pool_s, table = timed_sweep(cases, tmp / "pool", workers=cores)
            outcomes = ", ".join(f"{k} {v}" for k, v in table["outcome"].value_counts().items())
            cpu = table["cpu_s"].sum()
            print(f"{args.cases}-case sweep (direct, open water, 600 s limit; {outcomes}), process pool of {cores}:")
            print(f"  {pool_s:.1f} s = {args.cases / pool_s:.1f} cases/s  "
                  f"(target < 60 s for 200: {'met' if pool_s * 200 / args.cases < 60 else 'NOT met'}); "
                  f"1-min load average {load_before:.1f} -> {os.getloadavg()[0]:.1f} (others' work included)")
            print(f"  CPU {table['cpu_s'].median():.3f} s a case (median), {cpu:.1f} s in all = {cpu / cores:.1f} s on "
                  f"{cores} idle cores (derived); the workers got {cpu / (pool_s * cores):.0%} of the {cores} cores")
        if args.ratio_cases:
            other = study(tmp, args.ratio_cases, 600.0, seed=12).cases  # fresh cases: nothing cached anywhere
            load_before = os.getloadavg()[0]
            r = executor_ratios(list(other), args.chunk, cores)
            speedup, dask_ratio = r["one"] / r["pool"], r["dask"] / r["pool"]
            print(f"{args.ratio_cases} such cases in chunks of {args.chunk}, interleaved (executors started once; "
                  f"1-min load average {load_before:.1f} -> {os.getloadavg()[0]:.1f}, others' work included):")
            print(f"  one worker {r['one']:.1f} s, pool of {cores} {r['pool']:.1f} s: {speedup:.2f}x  "
                  f"(target >= 1.8x: {'met' if speedup >= 1.8 else 'NOT met'})")
            print(f"  Dask LocalCluster of {cores} x 1 thread {r['dask']:.1f} s = {dask_ratio:.2f} x the pool  "
                  f"(target within 20 %: {'met' if abs(dask_ratio - 1) <= 0.2 else 'NOT met'}); start-up with "
                  f"warm-up: pool {r['pool_start']:.1f} s, Dask {r['dask_start']:.1f} s; same outcomes: {r['same']}")
        if args.memory_cases:
            memory = study(tmp, args.memory_cases, 100.0)
            memory_s, rows = timed_sweep(memory, tmp / "memory", workers=cores)
            print(f"{args.memory_cases} short cases (100 s limit) on {cores} workers in {memory_s:.1f} s "
                  f"(CPU {rows['cpu_s'].sum():.0f} s); peak RSS per worker after its first -> last case:")
            for pid, group in rows.sort_values("worker_cases").groupby("worker_pid"):
                first, last = group.iloc[0], group.iloc[-1]
                growth = last["worker_peak_rss_mb"] / first["worker_peak_rss_mb"] - 1.0
                steps = " -> ".join(f"{group['worker_peak_rss_mb'].iloc[int(q * (len(group) - 1))]:.1f}"
                                    for q in (0.0, 0.25, 0.5, 0.75, 1.0))
                print(f"  worker {pid}: {int(last['worker_cases'])} cases, {first['worker_peak_rss_mb']:.1f} MB -> "
                      f"{last['worker_peak_rss_mb']:.1f} MB ({100 * growth:+.1f} %; at 0/25/50/75/100 % of its cases "
                      f"{steps} MB); current RSS {first['worker_rss_mb']:.1f} -> {last['worker_rss_mb']:.1f} MB")


if __name__ == "__main__":
    main()
