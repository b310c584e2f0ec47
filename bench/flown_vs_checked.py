"""Benchmark (issue 21, item 2): does the hull as flown stay inside the water the route check swept?

The route check sweeps the hull along each leg and rotates it about each waypoint
(``voronoi_planner.route_sweep_areas``), while the switcher changes waypoint up to its
tolerance early and the lookahead cuts the corner.  For each case (generated harbours,
``harbour_generator``, and alongside cases, ``quay_generator``) run with the direct simulator,
every step's hull at the ground-truth pose is compared with the union of the checked areas:
its **excess** is the farthest a hull corner lies outside that union (0 inside).  The
property the issue asks for is ``excess <= margin`` (the hull stays inside the checked area
plus the safety margin); reported per case with the largest excess, where it was (the
nearest waypoint), and the least hull clearance from land and quays over the run.

Run: .venv/bin/python bench/flown_vs_checked.py [--seeds N] [--alongside N] [--current-mps V]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
from pathlib import Path

import numpy as np
import shapely
import yaml

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

from ship_gnc_common.errors import ConfigError  # noqa: E402
from ship_gnc_common.stack_config import node_defaults  # noqa: E402
from ship_gnc_model.hull import hull_at  # noqa: E402
from ship_gnc_sim.direct import run_direct  # noqa: E402
from ship_guidance.harbour_generator import HullSpec, generate  # noqa: E402
from ship_guidance.harbour_map import map_from_geojson  # noqa: E402
from ship_guidance.hull_sweep import ObstacleIndex, excess_outside  # noqa: E402
from ship_guidance.mission import build_mission  # noqa: E402
from ship_guidance.quay_generator import generate_alongside  # noqa: E402
from ship_guidance.settings import planner_settings  # noqa: E402
from ship_guidance.voronoi_planner import route_sweep_areas  # noqa: E402

HULL = HullSpec()
GUIDANCE = node_defaults("guidance", Path(__file__).resolve().parent.parent / "config" / "ship_gnc.yaml")


def run_case(label: str, seed: int, g, dist: dict, tmp: Path) -> dict:
    map_file = tmp / f"{label}_{seed}.geojson"
    map_file.write_text(json.dumps(g.geojson))
    doc = g.scenario(map_file.name)
    if dist:
        doc["scenario"]["disturbances"] = {"seed": seed, **dist}
    scenario_file = tmp / f"{label}_{seed}.yaml"
    scenario_file.write_text(yaml.safe_dump(doc, sort_keys=False))
    row = {"case": f"{label} {seed}", "kind": g.kind}
    try:
        mission = build_mission({**GUIDANCE, "scenario": str(scenario_file)}, "bench")
        result = run_direct(scenario_file)
    except ConfigError as exc:
        row.update(outcome="refused", note=str(exc)[-100:])
        return row
    settings = planner_settings(GUIDANCE, HULL.beam_m, "bench", HULL.length_m)
    checked = shapely.union_all([a for _, a, _ in route_sweep_areas(mission.route, settings)])
    shapely.prepare(checked)
    truth = np.array(result.trace.truth)
    hull = settings.hull
    hulls = np.array([hull_at(hull, *p) for p in truth], dtype=object)
    out = excess_outside(checked, hulls)
    k = int(np.argmax(out))
    wps = np.array([(w.x_m, w.y_m) for w in mission.route.waypoints])
    near = int(np.argmin(np.hypot(*(wps - truth[k, :2]).T)))
    index = ObstacleIndex(map_from_geojson(g.geojson, "bench"))
    row.update(outcome=result.outcome, excess_m=float(out[k]), at=(float(truth[k, 0]), float(truth[k, 1])),
               near=f"{mission.route.waypoints[near].kind} {near}",
               over_margin=int((out > settings.safety_margin_m).sum()),
               steps=len(out), least_m=float(index.distances(hulls).min()), note="")
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=6, help="generated harbours (harbour_generator)")
    parser.add_argument("--alongside", type=int, default=4, help="alongside cases (quay_generator)")
    parser.add_argument("--current-mps", type=float, default=0.0, help="alongside cases: current along the quay")
    args = parser.parse_args()
    rows = []
    print(f"{'case':16} {'kind':14} {'outcome':10} {'excess m':>8} {'near':14} {'steps > margin':>14} "
          f"{'least m':>7}  note", flush=True)
    with tempfile.TemporaryDirectory(prefix="flown_") as tmp:
        cases = [("generated", s, generate(s), {}) for s in range(args.seeds)]
        cases += [("alongside", s, *generate_alongside(s, HULL, None, args.current_mps)) for s in range(args.alongside)]
        for label, seed, g, dist in cases:
            r = run_case(label, seed, g, dist, Path(tmp))
            rows.append(r)
            print(f"{r['case']:16} {r['kind']:14} {r['outcome']:10} {r.get('excess_m', math.nan):8.1f} "
                  f"{r.get('near', '-'):14} {r.get('over_margin', 0):14d} {r.get('least_m', math.nan):7.1f}  "
                  f"{r['note']}", flush=True)
    flown = [r for r in rows if "excess_m" in r]
    if flown:
        worst = max(flown, key=lambda r: r["excess_m"])
        print(f"\n{len(flown)} runs: largest excess {worst['excess_m']:.1f} m ({worst['case']}, near its "
              f"{worst['near']}); runs with a step beyond the safety margin "
              f"{sum(r['over_margin'] > 0 for r in flown)}; least hull clearance "
              f"{min(r['least_m'] for r in flown):.1f} m; load {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
