"""Benchmark: alongside berths at continuous quay walls and river banks (issue 21), run to the end.

Each seed of :func:`ship_guidance.quay_generator.generate_alongside` gives a quay wall, a wall
with moored ships ahead and astern, an inside quay corner or a river (straight or with a
bend) with a current along it; every case is planned and run with the direct simulator
(the same step objects and hull judge as the graph), in a process pool.  Reported per berth
type: docked / correctly refused / wrongly refused / contact (every case is feasible by
construction, so every refusal is a wrong one), the least hull clearance over the run against
the clearance the berth itself gives the hull (the hull must never come closer), the
largest speed toward the quay within the docking distance (target <= 0.1 m/s), time to dock
and the planning CPU time.

Run: .venv/bin/python bench/alongside_berths.py [--cases N] [--first K] [--current-mps V] [--noise]
[--workers W] [--kind KIND]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np
import yaml

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

from ship_gnc_common.errors import ConfigError  # noqa: E402
from ship_gnc_common.stack_config import node_defaults  # noqa: E402
from ship_gnc_model.hull import HullShape, hull_at  # noqa: E402
from ship_gnc_sim.direct import run_direct  # noqa: E402
from ship_guidance.harbour_generator import HullSpec  # noqa: E402
from ship_guidance.harbour_map import map_from_geojson  # noqa: E402
from ship_guidance.hull_sweep import ObstacleIndex  # noqa: E402
from ship_guidance.mission import build_mission  # noqa: E402
from ship_guidance.quay_generator import ALONGSIDE_KINDS, generate_alongside  # noqa: E402

HULL = HullSpec()
GUIDANCE = node_defaults("guidance", Path(__file__).resolve().parent.parent / "config" / "ship_gnc.yaml")
CLOSER_TOLERANCE_M = 0.5  # measured hull clearance below the berth's own by more than this counts


def run_case(seed: int, current_mps: float, noise: bool, kind: str | None) -> dict:
    """Plan and run one case; the row of the report (an unexpected error is a row too)."""
    try:
        return _run_case(seed, current_mps, noise, kind)
    except Exception as exc:  # noqa: BLE001 - reported, never hidden: the bench goes on with the other cases
        return {"seed": seed, "kind": kind or "?", "current_mps": current_mps, "outcome": "error", "plan_cpu_s": 0.0,
                "note": f"{type(exc).__name__}: {exc}"[:160]}


def _run_case(seed: int, current_mps: float, noise: bool, kind: str | None) -> dict:
    g, dist = generate_alongside(seed, HULL, kind, current_mps)
    with tempfile.TemporaryDirectory(prefix="alongside_") as tmp:
        map_file = Path(tmp) / "harbour.geojson"
        map_file.write_text(json.dumps(g.geojson))
        doc = g.scenario(map_file.name)
        if dist or noise:
            doc["scenario"]["disturbances"] = {"seed": seed, **dist}
        if noise:
            doc["scenario"]["disturbances"]["noise"] = {"enabled": True}
            doc["scenario"]["navigation"] = {"estimator.enabled": True}
        scenario_file = Path(tmp) / "scenario.yaml"
        scenario_file.write_text(yaml.safe_dump(doc, sort_keys=False))
        row = {"seed": seed, "kind": g.kind, "current_mps": dist.get("current", {}).get("speed_mps", 0.0)}
        cpu = time.thread_time()
        try:
            mission = build_mission({**GUIDANCE, "scenario": str(scenario_file)}, "bench")
        except ConfigError as exc:
            row.update(outcome="refused", plan_cpu_s=time.thread_time() - cpu, note=str(exc)[-160:])
            return row
        row["plan_cpu_s"] = time.thread_time() - cpu
        row["manoeuvre"] = mission.route.manoeuvre
        row["side"] = mission.route.berth_side
        try:
            result = run_direct(scenario_file)
        except ConfigError as exc:
            row.update(outcome="refused", note=str(exc)[-160:])
            return row
    harbour = map_from_geojson(g.geojson, "generated")
    index = ObstacleIndex(harbour)
    hull = HullShape(HULL.length_m, HULL.beam_m)
    berth = mission.route.waypoints[-1]
    berth_clear = float(index.distances(np.array([hull_at(hull, berth.x_m, berth.y_m, berth.yaw_rad)]))[0])
    truth = np.array(result.trace.truth)
    speeds = np.array(result.trace.speed_mps)
    n = min(len(truth), len(speeds))
    clear = index.distances(np.array([hull_at(hull, *p) for p in truth[:n]], dtype=object))
    near = np.hypot(truth[:n, 0] - berth.x_m, truth[:n, 1] - berth.y_m) <= 5.0
    lateral = float(np.abs(speeds[:n, 1][near]).max()) if near.any() else math.nan
    row.update(outcome=result.outcome, least_clear_m=float(clear.min()), berth_clear_m=berth_clear,
               arrival_lateral_mps=lateral, dock_s=result.report.get("time_to_dock_s"), note="")
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", type=int, default=12)
    parser.add_argument("--first", type=int, default=0)
    parser.add_argument("--current-mps", type=float, default=0.0, help="largest current along the quay/channel")
    parser.add_argument("--noise", action="store_true", help="measurement noise, with the estimator")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--kind", choices=ALONGSIDE_KINDS, default=None)
    args = parser.parse_args()
    seeds = range(args.first, args.first + args.cases)
    started = time.perf_counter()
    print(f"{'seed':>4} {'kind':12} {'how':10} {'side':9} {'current':>7} {'outcome':10} {'least':>6} "
          f"{'berth':>6} {'lat v':>6} {'dock':>6} {'plan CPU':>8}  note", flush=True)
    rows = []
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        for r in pool.map(run_case, seeds, [args.current_mps] * len(seeds), [args.noise] * len(seeds),
                          [args.kind] * len(seeds)):
            rows.append(r)
            print_row(r)
    summary(rows)
    print(f"wall {time.perf_counter() - started:.0f} s, {args.workers} workers, load {os.getloadavg()[0]:.1f}")


def print_row(r: dict) -> None:
    """One case, as it completes."""
    dock = f"{r['dock_s']:.0f}" if r.get("dock_s") is not None else "-"
    print(f"{r['seed']:4d} {r['kind']:12} {r.get('manoeuvre', '-'):10} {str(r.get('side')):9} "
          f"{r['current_mps']:7.2f} {r['outcome']:10} {r.get('least_clear_m', math.nan):6.1f} "
          f"{r.get('berth_clear_m', math.nan):6.1f} {r.get('arrival_lateral_mps', math.nan):6.3f} {dock:>6} "
          f"{r['plan_cpu_s']:7.2f}s  {r.get('note', '')}", flush=True)


def summary(rows: list[dict]) -> None:
    """Per berth type and in sum."""
    by = defaultdict(list)
    for r in rows:
        by[r["kind"]].append(r)
    by["all"] = rows
    print(f"\n{'type':12} {'cases':>5} {'docked':>6} {'refused':>7} {'contact':>7} {'other':>5} {'closer':>6} "
          f"{'least m':>7} {'lat v max':>9} {'dock med s':>10} {'plan p95 s':>10}")
    for kind, rs in by.items():
        docked = [r for r in rs if r["outcome"] == "docked"]
        refused = sum(r["outcome"] == "refused" for r in rs)  # all feasible: every refusal is wrong
        contact = sum(r["outcome"].startswith("collision") for r in rs)
        other = len(rs) - len(docked) - refused - contact
        closer = sum(r.get("least_clear_m", math.inf) < r.get("berth_clear_m", 0.0) - CLOSER_TOLERANCE_M for r in rs)
        least = min((r["least_clear_m"] for r in rs if "least_clear_m" in r), default=math.nan)
        lat = max((r["arrival_lateral_mps"] for r in docked if math.isfinite(r["arrival_lateral_mps"])),
                  default=math.nan)
        dock = np.median([r["dock_s"] for r in docked]) if docked else math.nan
        plan = np.percentile([r["plan_cpu_s"] for r in rs], 95)
        print(f"{kind:12} {len(rs):5d} {len(docked):6d} {refused:7d} {contact:7d} {other:5d} {closer:6d} "
              f"{least:7.1f} {lat:9.3f} {dock:10.0f} {plan:10.2f}")
    print("refused = wrongly refused (every case is feasible by construction); closer = runs whose hull came "
          f"closer than the berth's own clearance by more than {CLOSER_TOLERANCE_M} m")


if __name__ == "__main__":
    main()
