"""Benchmark: South Harbour docking in the direct simulator against the graph, same run.

Prints, on one core (this process pinned to the last one): the direct run's real-time
factor (sim seconds per wall second) for the mission loop alone; for the whole case
(``run_direct``: scenario loaded, node settings checked, blocks and QP built, report made),
once as a process's first case (the route planned too) and then as a sweep's later case
with the same map, start and berth (the route reused), and with the bag written; the
graph's (``ship-gnc run``: its run part and with start-up); their ratios; the largest
difference of the two runs' ground truth (the transports must agree); and where the direct
loop's time goes (cProfile, top functions); the loop again with a corridor grown every step
(``corridor.reuse_steps`` 0: what the reuse rule saves), corridors reused and obstacle rows
formed.  Target: direct >= 20,000x.
Run: make bench  (or .venv/bin/python bench/direct_run.py [--runs N])
"""

from __future__ import annotations

import cProfile
import os
import pstats
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

from ship_gnc_bag.bag_read import read_bag  # noqa: E402
from ship_gnc_run.stack import stack_parameters  # noqa: E402
from ship_gnc_sim.direct import DirectSimulator, run_direct  # noqa: E402

SHIP_GNC = Path(sys.prefix) / "lib" / "ship_gnc_bringup" / "ship-gnc"
TARGET = 20_000.0


def loop_only(extra_guidance: dict | None = None) -> tuple[float, float]:
    """(sim s, wall s) of the mission loop alone (planned and built beforehand), on one
    BLAS thread as run_direct runs it; ``extra_guidance``: guidance parameters over the defaults."""
    with threadpool_limits(limits=1, user_api="blas"):
        params = stack_parameters("south_harbour")
        if extra_guidance:
            params = replace(params, guidance={**params.guidance, **extra_guidance})
        sim = DirectSimulator(params)
        start = time.perf_counter()
        sim.run()
        return sim.sim_s, time.perf_counter() - start


def whole_case(bag_dir: Path | None = None) -> tuple[float, float]:
    """(sim s, wall s) of run_direct: load, plan, build, run, report."""
    start = time.perf_counter()
    result = run_direct("south_harbour", bag_dir=bag_dir)
    assert result.outcome == "docked", result.outcome
    return result.sim_s, time.perf_counter() - start


def graph_run(out: Path) -> tuple[float, float, float]:
    """(sim s, run wall s, start-up s) of ``ship-gnc run`` as it prints them."""
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    text = subprocess.run([str(SHIP_GNC), "run", "south_harbour", "--out", str(out), "--progress-period", "1e9"],
                          capture_output=True, text=True, env=env, timeout=900).stdout
    sim, wall, startup = re.search(r"(\d+) s simulated in ([\d.]+) s wall \(x\d+\), start-up ([\d.]+) s", text).groups()
    return float(sim), float(wall), float(startup)


def truth(bag: Path) -> dict[int, tuple]:
    rows = {}
    for _, _, m in read_bag(bag, topics={"/ship/ground_truth"}):
        p, q = m.pose.pose.position, m.pose.pose.orientation
        rows[m.header.stamp.sec * 10**9 + m.header.stamp.nanosec] = (p.x, p.y, q.z, q.w)
    return rows


def main() -> None:
    runs = int(sys.argv[sys.argv.index("--runs") + 1]) if "--runs" in sys.argv else 3
    core = max(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {core})
    cold = whole_case()  # the first case of a process: the route planned, the caches filled
    loops = np.array([loop_only() for _ in range(runs)])
    grown = np.array([loop_only({"corridor.reuse_steps": 0}) for _ in range(runs)])  # a corridor every step
    cases = np.array([whole_case() for _ in range(runs)])
    with tempfile.TemporaryDirectory() as tmp:
        bagged = np.array([whole_case(Path(tmp) / f"direct{k}" / "bag") for k in range(runs)])
        os.sched_setaffinity(0, os.sched_getaffinity(0) | set(range(os.cpu_count() or 1)))
        g_sim, g_wall, g_startup = graph_run(Path(tmp) / "graph")
        a, b = truth(Path(tmp) / "direct0" / "bag"), truth(Path(tmp) / "graph" / "bag")
        common = sorted(set(a) & set(b))
        diff = float(np.max(np.abs(np.array([a[k] for k in common]) - np.array([b[k] for k in common]))))
    rtf = {name: float(np.median(r[:, 0] / r[:, 1])) for name, r in
           (("loop", loops), ("case", cases), ("case with bag", bagged))}
    rtf["first case"] = cold[0] / cold[1]
    steps = loops[0, 0] / 10.0 + 1.0  # control steps of 10 s, t = 0 included
    graph_rtf, graph_total = g_sim / g_wall, g_sim / (g_wall + g_startup)
    print(f"South Harbour docking, direct simulator on core {core}, {runs} runs each (median):")
    for name, value in rtf.items():
        print(f"  direct {name:14}: x{value:8.0f} real time  ({value / graph_rtf:5.1f}x the graph's run part, "
              f"{value / graph_total:6.1f}x the graph with start-up)")
    print(f"  graph (ship-gnc run)  : x{graph_rtf:8.0f} run part, x{graph_total:.0f} with {g_startup:.1f} s start-up")
    grown_rtf = float(np.median(grown[:, 0] / grown[:, 1]))
    print(f"  loop per control step : {1e3 * np.median(loops[:, 1]) / steps:.3f} ms; with a corridor grown every step "
          f"(corridor.reuse_steps 0) {1e3 * np.median(grown[:, 1]) / steps:.3f} ms, x{grown_rtf:.0f} "
          f"(reuse {rtf['loop'] / grown_rtf:.2f}x, same run)")
    print(f"  target direct >= {TARGET:.0f}x: loop {'met' if rtf['loop'] >= TARGET else 'NOT met'}, "
          f"whole case {'met' if rtf['case'] >= TARGET else 'NOT met'}")
    print(f"  same ground truth as the graph over {len(common)} steps: max difference {diff:.1e}")
    os.sched_setaffinity(0, {core})
    sim = DirectSimulator(stack_parameters("south_harbour"))
    profile = cProfile.Profile()
    with threadpool_limits(limits=1, user_api="blas"):
        profile.enable()
        sim.run()
        profile.disable()
    safety, rows = sim.guidance.safety, sim.controller.obstacle_rows
    print(f"  corridors reused on {safety.corridor_reused} of {len(sim.trace.t_s)} steps; obstacle rows formed on "
          f"{rows.prepared} (the bound cleared the rest)")
    stats = pstats.Stats(profile)
    total = stats.total_tt
    print(f"  where the direct loop's time goes (cProfile, {total:.2f} s under the profiler):")
    rows = sorted(stats.stats.items(), key=lambda kv: kv[1][2], reverse=True)[:8]
    for (file, line, name), (_, calls, tottime, _, _) in rows:
        print(f"    {100 * tottime / total:5.1f} %  {calls:7d} calls  {Path(file).name}:{line} {name}")


if __name__ == "__main__":
    main()
