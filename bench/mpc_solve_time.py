"""Benchmark (issue 17): the MPC's solve time with the default turning prediction against the
thesis preset (parallel prediction, set-point), the same scenario in the same run.

Each variant is one direct South Harbour run (calm unless ``--current``); the numbers are the
MPC's own solve-time statistics (``report.json``'s ``mpc_solve_time_*``: DAQP time including
the per-step Hessian updates and the real-time iterations) and the run's wall time. On a
shared machine the absolute times move with the load: the ratio of the two variants, measured
one after the other, is the figure to compare (targets: median <= 0.3 ms, p99 <= 1.5 ms on an
idle core).

Run: .venv/bin/python bench/mpc_solve_time.py [--time-s 6000] [--current 0.5 180]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

from ship_gnc_sim.direct import run_direct  # noqa: E402

VARIANTS = {
    "turning + trajectory (default)": {},
    "parallel + set-point (thesis preset)": {"mpc": {"prediction": "parallel", "reference_mode": "setpoint"}},
}
TARGET_MEDIAN_MS, TARGET_P99_MS = 0.3, 1.5


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--time-s", type=float, default=6000.0, help="simulated time limit (s)")
    parser.add_argument("--current", type=float, nargs=2, metavar=("SPEED_MPS", "TOWARD_DEG"))
    args = parser.parse_args()
    base: dict = {"limits": {"time_s": args.time_s}}
    if args.current:
        base["disturbances"] = {"current": {"speed_mps": args.current[0], "set_toward_deg": args.current[1]}}
    rows = {}
    tmp = tempfile.TemporaryDirectory(prefix="mpc_solve_time_")
    for i, (name, overrides) in enumerate(VARIANTS.items()):
        # the solve-time statistics come from the MPC's diagnostics in the run's bag
        result = run_direct("south_harbour", {**base, **overrides}, bag_dir=Path(tmp.name) / str(i) / "bag")
        rep = result.report
        rows[name] = (rep["mpc_solve_time_median_ms"], rep["mpc_solve_time_p99_ms"], result.wall_s,
                      result.sim_s, result.outcome)
        med, p99, wall, sim, outcome = rows[name]
        print(f"{name:40s} solve median {med:7.3f} ms  p99 {p99:7.2f} ms  "
              f"loop x{sim / wall:6.0f} real time  ({outcome} at {sim:.0f} s)", flush=True)
    tmp.cleanup()
    (tm, tp, tw, ts, _), (pm, pp, pw, ps, _) = rows.values()
    print(f"ratio default / preset: median {tm / pm:.1f}x  p99 {tp / pp:.1f}x  "
          f"wall per simulated second {(tw / ts) / (pw / ps):.1f}x")
    print(f"targets (idle core): median <= {TARGET_MEDIAN_MS} ms: {'yes' if tm <= TARGET_MEDIAN_MS else 'no'}; "
          f"p99 <= {TARGET_P99_MS} ms: {'yes' if tp <= TARGET_P99_MS else 'no'}")


if __name__ == "__main__":
    main()
