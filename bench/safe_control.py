"""Issue 9's targets, measured: South Harbour cases with the MPC's safety rows on and off.

Runs every case of ``config/studies/south_harbour_safe_control.yaml`` in the direct
simulator (the graph's step objects in one process) and prints, per case: the outcome, the
least hull clearance to land and quays over the whole run and while faster than 1 m/s
(ground truth, the outcome judge's pentagon hull), the arrival speed (when the ship first
comes within the docking distance of the berth), sway saturation, thrust energy (the
integral of |tau| |nu| over the run, MJ), and the MPC's slack counters: steps with a
slack, steps where the hard problem was feasible but a slack came back (re-solved hard,
must stay rare) and steps whose hard problem was infeasible.
Run: .venv/bin/python bench/safe_control.py [case-name-substring ...]
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

from ship_gnc_common.safe_yaml import load_yaml_file  # noqa: E402
from ship_gnc_model.hull import hull_polygon  # noqa: E402
from ship_gnc_run.stack import stack_parameters  # noqa: E402
from ship_gnc_sim.direct import DirectSimulator, merged_scenario_file  # noqa: E402
from ship_guidance.corridor import obstacles_of  # noqa: E402

STUDY = REPO / "config" / "studies" / "south_harbour_safe_control.yaml"
FAST_MPS = 1.0


def run_case(scenario: str, case: dict) -> dict:
    overrides = {k: v for k, v in case.items() if k != "name"}
    with tempfile.TemporaryDirectory() as tmp:
        path, extra = merged_scenario_file(scenario, overrides, Path(tmp))
        params = stack_parameters(path, extra=extra)
    sim = DirectSimulator(params, None)
    started = time.perf_counter()
    energy = 0.0
    while True:
        done = sim.step()
        if sim.trace.command:
            u, nu = sim.trace.command[-1], sim.trace.speed_mps[-1]
            energy += float(abs(u[0] * nu[0]) + abs(u[1] * nu[1])) * float(params.plant["step_period_s"])
        if done:
            break
    wall = time.perf_counter() - started
    outcome, _ = sim.outcome()
    tr, v = sim.trace, sim.vessel
    obstacles = obstacles_of(sim.scenario.harbour.land, list(sim.scenario.harbour.quays))
    clear = np.array([obstacles.distance(hull_polygon(x, y, a, v.length_m, v.beam_m)) for x, y, a in tr.truth])
    speed = np.array([math.hypot(u, w) for u, w, _ in tr.speed_mps])
    bx, by = sim.scenario.berth[0], sim.scenario.berth[1]
    near = np.nonzero(np.hypot(*(np.array([t[:2] for t in tr.truth]) - [bx, by]).T)
                      <= sim.guidance.switcher.docking.position_m)[0]
    cmd = np.array(tr.command) if tr.command else np.zeros((1, 3))
    sway_sat = float(np.mean(np.abs(cmd[:, 1]) >= 0.999 * v.thrusters.max_force[1]))
    fast = speed > FAST_MPS
    return {"case": case["name"], "outcome": outcome, "sim_s": sim.sim_s, "wall_s": wall,
            "min_clear_m": float(clear.min()),
            "fast_min_clear_m": float(clear[fast].min()) if fast.any() else math.nan,
            "arrival_mps": float(speed[near[0]]) if len(near) else math.nan,
            "sway_saturated": sway_sat, "energy_mj": energy / 1e6,
            "slack_steps": dict(sim.mpc.slack_counts), "iteration_limit": sim.mpc.hard_iteration_limit,
            "hard_infeasible": sim.mpc.hard_infeasible, "mpc_steps": sum(sim.mpc.status_counts.values())}


def main() -> None:
    study = load_yaml_file(STUDY)["sweep"]
    wanted = sys.argv[1:]
    print(f"{'case':58s} {'outcome':10s} {'t (s)':>6s} {'min clr':>8s} {'>1m/s':>7s} {'arrive':>7s} "
          f"{'sway sat':>8s} {'E (MJ)':>7s}  slack steps / hard iteration limit / infeasible")
    for case in study["cases"]:
        if wanted and not any(w in case["name"] for w in wanted):
            continue
        r = run_case(study["scenario"], case)
        print(f"{r['case']:58s} {r['outcome'].split(':')[0]:10s} {r['sim_s']:6.0f} {r['min_clear_m']:8.2f} "
              f"{r['fast_min_clear_m']:7.2f} {r['arrival_mps']:7.3f} {r['sway_saturated']:8.1%} "
              f"{r['energy_mj']:7.0f}  {r['slack_steps']} / {r['iteration_limit']} / {r['hard_infeasible']}"
              f"   [{r['mpc_steps']} steps, {r['wall_s']:.1f} s wall]", flush=True)
        if r["outcome"].startswith("aborted"):
            print(f"{'':58s} {r['outcome']}")


if __name__ == "__main__":
    main()
