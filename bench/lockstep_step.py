"""Benchmark: the lockstep graph's wall time per control step against the direct loop's, same run.

The lockstep graph (``ship-gnc run``: plant, guidance, navigation, MPC and recorder as
separate processes) and the direct loop (the same blocks in this process) run the same
scenario with the same time limit, alternately, ``--runs`` times.  Printed per pair and as
medians: the graph's wall milliseconds per step (its run part: "N s simulated in W s wall"),
the direct loop's (the step loop alone), their ratio (the cost of the processes and the
middleware per step, the number this benchmark watches), both real-time factors and the load
average.  A machine's load moves both numbers; their ratio much less.
Run: .venv/bin/python bench/lockstep_step.py [--runs N] [--scenario NAME] [--sim-s S]
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

from ship_gnc_common.stack_config import resolve_scenario_file  # noqa: E402
from ship_gnc_run.stack import stack_parameters  # noqa: E402
from ship_gnc_sim.direct import DirectSimulator  # noqa: E402

SHIP_GNC = Path(sys.prefix) / "lib" / "ship_gnc_bringup" / "ship-gnc"


def limited_scenario(name: str, sim_s: float, workdir: Path) -> Path:
    """The scenario file with its time limit set to ``sim_s`` (its map path made absolute)."""
    path = resolve_scenario_file(name)
    text = path.read_text().replace("../maps/", f"{path.parent.parent / 'maps'}/")
    text = re.sub(r"limits:\s*\{[^}]*\}", f"limits: {{time_s: {sim_s}}}", text)
    out = workdir / path.name
    out.write_text(text)
    return out


def graph_step_ms(scenario: Path, workdir: Path) -> tuple[float, float]:
    """(wall ms per step, real-time factor) of the lockstep graph's run part."""
    out = subprocess.run([str(SHIP_GNC), "run", str(scenario), "--out", str(workdir / "graph"), "--no-report",
                          "--progress-period", "1e9"], capture_output=True, text=True, timeout=1800).stdout
    found = re.search(r"(\d+) s simulated in ([\d.]+) s wall", out)
    if found is None:
        raise SystemExit(f"ship-gnc run printed no run time:\n{out[-2000:]}")
    sim_s, wall_s = (float(v) for v in found.groups())
    step_s = float(stack_parameters(str(scenario)).plant["step_period_s"])
    return 1e3 * wall_s / (sim_s / step_s), sim_s / wall_s


def direct_step_ms(scenario: Path) -> tuple[float, float]:
    """(wall ms per step, real-time factor) of the direct loop alone (built before the clock starts)."""
    sim = DirectSimulator(stack_parameters(str(scenario)))
    steps, start = 0, time.perf_counter()
    while not sim.step():
        steps += 1
    wall = time.perf_counter() - start
    return 1e3 * wall / max(steps, 1), sim.sim_s / wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=3)
    parser.add_argument("--scenario", default="south_harbour")
    parser.add_argument("--sim-s", type=float, default=1500.0, help="the runs' time limit (sim s)")
    args = parser.parse_args()
    ratios, graphs, directs = [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        scenario = limited_scenario(args.scenario, args.sim_s, Path(tmp))
        direct_step_ms(scenario)  # the route planned and the numba kernels loaded once, off the clock
        for run in range(args.runs):
            with tempfile.TemporaryDirectory() as run_dir:
                load = os.getloadavg()[0]
                graph_ms, graph_rtf = graph_step_ms(scenario, Path(run_dir))
                direct_ms, direct_rtf = direct_step_ms(scenario)
            ratios.append(graph_ms / direct_ms)
            graphs.append(graph_ms)
            directs.append(direct_ms)
            print(f"run {run + 1}: graph {graph_ms:.2f} ms a step (x{graph_rtf:.0f}), direct {direct_ms:.3f} ms "
                  f"(x{direct_rtf:.0f}): graph / direct {ratios[-1]:.1f}  (load {load:.1f})")
    print(f"{args.scenario}, {args.sim_s:.0f} s, lockstep: graph median {np.median(graphs):.2f} ms a step, "
          f"direct median {np.median(directs):.3f} ms; graph / direct median {np.median(ratios):.1f} "
          f"(min {min(ratios):.1f}, max {max(ratios):.1f})")


if __name__ == "__main__":
    main()
