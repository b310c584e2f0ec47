"""Benchmark: the direct loop's speed (x real time) against a baseline tree, in the same run.

The loop is the South Harbour docking's mission loop in the direct simulator (planned and
built beforehand, hull judge on, no bag; ``bench/direct_run.py`` times the whole case and
the graph).  Each measurement is a fresh process that runs the loop twice and times the
second run (the first loads numba's kernels and fills the caches), on one BLAS thread.
The installed tree and, with ``--baseline SRC``, a baseline source tree (e.g. ``git archive
main src config | tar -x -C /tmp/base``: its ``src/*`` packages first on ``sys.path``, its
``config/``) alternate, so both see the same machine load.  Printed per tree: the medians
of CPU time and wall time per run and per control step, x real time on both clocks (sim s
per CPU s is what an idle core would give; on a loaded machine the wall is longer), and the
best (least disturbed) run's CPU time; then the ratio of the two trees.  Target: >= 20,000x on an idle core.

Run:  .venv/bin/python bench/direct_loop.py [--runs N] [--baseline SRC_TREE] [--scenario NAME]
      [--profile]   (cProfile of the installed tree's loop: the functions that take the time)
      [--blocks]    (CPU time inside each block's step methods, timed around each call)
      [--estimator-off]  (``navigation.estimator.enabled: false``: measurements straight through)
"""

from __future__ import annotations

import argparse
import collections
import cProfile
import functools
import importlib
import json
import os
import pstats
import statistics
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

TARGET = 20_000.0
# (module, class, method) timed by --blocks; nested ones are inside the ones above them
BLOCK_METHODS = [
    ("ship_gnc_sim.closed_loop", "ControlLoop", "respond"),
    ("ship_mpc.mpc_step", "MpcBlock", "step"), ("ship_mpc.mpc_step", "MpcBlock", "_limits"),
    ("ship_mpc.controller", "MpcController", "step"), ("ship_mpc.controller", "MpcController", "_bounds"),
    ("ship_mpc.controller", "MpcController", "_solve"), ("ship_mpc.qp_backends", "DaqpBackend", "solve"),
    ("ship_mpc.obstacle_rows", "ObstacleRows", "clears"), ("ship_mpc.obstacle_rows", "ObstacleRows", "violation"),
    ("ship_mpc.controller", "MpcController", "predicted_eta"),
    ("ship_mpc.thrust_authority", "ThrustAuthority", "update"),
    ("ship_navigation.navigation_step", "NavigationBlock", "_process"),
    ("ship_navigation.estimator", "ShipEkf", "update"), ("ship_navigation.estimator", "ShipEkf", "_predict"),
    ("ship_navigation.estimator", "ShipEkf", "_correct"),
    ("ship_guidance.guidance_step", "GuidanceBlock", "step_pose"),
    ("ship_guidance.safety", "SafetyMonitor", "corridor"),
    ("ship_guidance.guidance_step", "GuidanceBlock", "step_thrust_need"),
    ("ship_guidance.guidance_step", "GuidanceBlock", "step_twist"),
    ("ship_plant.plant_step", "PlantBlock", "measure"), ("ship_plant.plant_step", "PlantBlock", "finish_step"),
    ("ship_gnc_run.outcome", "HullJudge", "step"),
]


def time_blocks() -> tuple[collections.Counter, collections.Counter]:
    """Wrap :data:`BLOCK_METHODS` with CPU-time accumulators (this thread's clock)."""
    spent, calls = collections.Counter(), collections.Counter()
    for module, cls_name, name in BLOCK_METHODS:
        cls = getattr(importlib.import_module(module), cls_name)
        inner, label = getattr(cls, name), f"{cls_name}.{name}"

        @functools.wraps(inner)
        def timed(*args, inner=inner, label=label, **kwargs):
            start = time.thread_time()
            try:
                return inner(*args, **kwargs)
            finally:
                spent[label] += time.thread_time() - start
                calls[label] += 1

        setattr(cls, name, timed)
    return spent, calls


def child(scenario: str, profile: bool, blocks: bool = False, estimator: bool = True) -> None:
    """One measurement: the loop twice, the second timed; prints one JSON line."""
    from threadpoolctl import threadpool_limits

    from ship_gnc_run.stack import stack_parameters
    from ship_gnc_sim.direct import DirectSimulator

    spent, calls = time_blocks() if blocks else (None, None)
    params = stack_parameters(scenario)
    if not estimator:
        params = replace(params, navigation={**params.navigation, "estimator.enabled": False})
    with threadpool_limits(limits=1, user_api="blas"):
        DirectSimulator(params).run()  # warm: numba kernels loaded, caches filled
        if spent is not None:
            spent.clear()
            calls.clear()
        sim = DirectSimulator(params)
        prof = cProfile.Profile() if profile else None
        wall0, cpu0 = time.perf_counter(), time.process_time()
        if prof is not None:
            prof.enable()
        sim.run()
        if prof is not None:
            prof.disable()
        wall, cpu = time.perf_counter() - wall0, time.process_time() - cpu0
    if prof is not None:
        stats = pstats.Stats(prof)
        total = stats.total_tt
        print(f"cProfile of the loop ({total:.2f} s under the profiler), own time:", file=sys.stderr)
        for (file, line, name), (_, calls, tottime, cumtime, _) in sorted(
                stats.stats.items(), key=lambda kv: kv[1][2], reverse=True)[:25]:
            print(f"  {100 * tottime / total:5.1f} % own {100 * cumtime / total:5.1f} % with callees {calls:7d} calls "
                  f" {Path(file).parent.name}/{Path(file).name}:{line} {name}", file=sys.stderr)
    if spent is not None:
        steps = len(sim.trace.t_s)
        print(f"CPU time inside each block ({cpu:.3f} s in all, {steps} steps; nested rows are inside "
              "the rows above them):", file=sys.stderr)
        for label, value in spent.most_common():
            print(f"  {100 * value / cpu:5.1f} %  {1e6 * value / steps:7.1f} us a step  {calls[label]:5d} calls"
                  f"  {label}", file=sys.stderr)
    print(json.dumps({"sim_s": sim.sim_s, "wall_s": wall, "cpu_s": cpu, "steps": len(sim.trace.t_s),
                      "outcome": sim.outcome()[0]}))


def measure(tree: Path | None, scenario: str, profile: bool = False, blocks: bool = False,
            estimator: bool = True) -> dict:
    """One child process on the installed tree (``tree`` None) or on a baseline source tree."""
    env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    if tree is not None:
        packages = sorted(str(p) for p in (tree / "src").iterdir() if (p / p.name / "__init__.py").is_file())
        env["PYTHONPATH"] = os.pathsep.join([*packages, env.get("PYTHONPATH", "")])
        env["SHIP_GNC_CONFIG_DIR"] = str(tree / "config")
    args = [sys.executable, __file__, "--child", "--scenario", scenario, *(["--profile"] if profile else []),
            *(["--blocks"] if blocks else []), *([] if estimator else ["--estimator-off"])]
    out = subprocess.run(args, env=env, capture_output=True, text=True, check=False)
    if out.returncode != 0:
        raise RuntimeError(f"{'baseline' if tree else 'installed'} run failed:\n{out.stderr[-3000:]}")
    if profile or blocks:
        print(out.stderr, end="")
    return json.loads(out.stdout.strip().splitlines()[-1])


def summary(name: str, runs: list[dict]) -> dict:
    cpu = statistics.median(r["cpu_s"] for r in runs)
    wall = statistics.median(r["wall_s"] for r in runs)
    sim, steps = runs[0]["sim_s"], runs[0]["steps"]
    best = min(r["cpu_s"] for r in runs)  # the run least disturbed by the machine's other work
    row = {"cpu": cpu, "wall": wall, "best": best, "x_cpu": sim / cpu, "x_wall": sim / wall}
    print(f"  {name:9s}: {steps} steps, {sim:.0f} s simulated, {runs[0]['outcome']}; CPU {cpu:.3f} s "
          f"({1e3 * cpu / steps:.3f} ms a step, x{row['x_cpu']:,.0f} real time), wall {wall:.3f} s "
          f"({1e3 * wall / steps:.3f} ms a step, x{row['x_wall']:,.0f}); best CPU {best:.3f} s "
          f"(x{sim / best:,.0f}); runs: "
          + ", ".join(f"{r['cpu_s']:.3f}/{r['wall_s']:.3f}" for r in runs) + " s CPU/wall")
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--baseline", type=Path, default=None, help="a source tree (src/, config/) to compare with")
    parser.add_argument("--scenario", default="south_harbour")
    parser.add_argument("--profile", action="store_true")
    parser.add_argument("--blocks", action="store_true")
    parser.add_argument("--estimator-off", action="store_true")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        child(args.scenario, args.profile, args.blocks, not args.estimator_off)
        return
    trees = [("installed", None)] + ([("baseline", args.baseline.resolve())] if args.baseline else [])
    results: dict[str, list[dict]] = {name: [] for name, _ in trees}
    for _ in range(args.runs):  # alternating, so that both trees see the same load
        for name, tree in trees:
            results[name].append(measure(tree, args.scenario, estimator=not args.estimator_off))
    load = os.getloadavg()
    off = ", estimator off" if args.estimator_off else ""
    print(f"direct loop, {args.scenario}{off}, {args.runs} runs per tree (median), load average "
          f"{load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} on {os.cpu_count()} cores:")
    rows = {name: summary(name, runs) for name, runs in results.items()}
    if "baseline" in rows:
        b, n = rows["baseline"], rows["installed"]
        print(f"  installed / baseline: {b['cpu'] / n['cpu']:.2f}x faster in CPU time (medians; best runs "
              f"{b['best'] / n['best']:.2f}x), {b['wall'] / n['wall']:.2f}x in wall time")
    met = rows["installed"]["x_cpu"] >= TARGET
    print(f"  target x{TARGET:,.0f} (CPU clock, as an idle core): {'met' if met else 'NOT met'}")
    if args.profile:
        measure(None, args.scenario, profile=True, estimator=not args.estimator_off)
    if args.blocks:
        measure(None, args.scenario, blocks=True, estimator=not args.estimator_off)


if __name__ == "__main__":
    main()
