"""Benchmark: the whole South Harbour run in lockstep with recording on.

Prints the start-up time (processes up and the graph connected) and the run's wall time
and real-time factor (sim seconds per wall second), as `ship-gnc run` measures them,
beside the targets (start-up under 5 s, at least 200 times faster than real time), and the
MPC node's step time over the docking run (state callback entry to command publish, from
the run's report), in the default placement and with ``--low-latency``.
Run: make bench  (or .venv/bin/python bench/docking_run.py [--runs N])
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

SHIP_GNC = Path(sys.prefix) / "lib" / "ship_gnc_bringup" / "ship-gnc"


def one_run(*extra: str) -> tuple[float, float, float, float, float, float]:
    """(start-up s, sim s, wall s, real-time factor, MPC step median ms, p99 ms) of one run."""
    with tempfile.TemporaryDirectory() as tmp:
        env = {**os.environ, "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
        out = subprocess.run([str(SHIP_GNC), "run", "south_harbour", "--out", f"{tmp}/run", "--progress-period", "1e9",
                              *extra], capture_output=True, text=True, env=env, timeout=900).stdout
        report = json.loads(Path(f"{tmp}/run/report.json").read_text())
    startup = float(re.search(r"graph connected in ([\d.]+) s", out).group(1))
    sim, wall = (float(v) for v in re.search(r"(\d+) s simulated in ([\d.]+) s wall", out).groups())
    return startup, sim, wall, sim / wall, report["mpc_step_time_median_ms"], report["mpc_step_time_p99_ms"]


def main() -> None:
    runs = int(sys.argv[sys.argv.index("--runs") + 1]) if "--runs" in sys.argv else 3
    for label, extra in (("default placement", ()), ("--low-latency", ("--low-latency",))):
        results = np.array([one_run(*extra) for _ in range(runs)])
        startup, sim, wall, rtf, step_median, step_p99 = results.T
        print(f"South Harbour docking, lockstep, recording on, {label}, {runs} runs:")
        print(f"  start-up (processes up, graph connected): median {np.median(startup):.2f} s, "
              f"max {startup.max():.2f} s  (target < 5 s: {'met' if startup.max() < 5 else 'NOT met'})")
        print(f"  run: {np.median(sim):.0f} s simulated in median {np.median(wall):.2f} s wall")
        print(f"  real-time factor: median {np.median(rtf):.0f}x, min {rtf.min():.0f}x"
              f"  (target >= 200x: {'met' if rtf.min() >= 200 else 'NOT met'})")
        print(f"  MPC node step over the run: median {np.median(step_median):.3f} ms "
              f"(worst run {step_median.max():.3f}), p99 {np.median(step_p99):.3f} ms (worst run {step_p99.max():.3f})")

if __name__ == "__main__":
    main()
