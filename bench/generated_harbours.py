"""Benchmark: docking in generated harbours (issue 8), every scenario run to the end.

Each seed of :mod:`ship_guidance.harbour_generator` gives a harbour (islands, a wall, a basin,
a pier, quays, a harbour speed zone) with a berth whose feasibility is known by construction,
a random start and heading.  Every scenario is checked and, when it plans, run to its end
with the direct simulator (``ship_gnc_sim.direct.run_direct``, the same step objects and
hull judge as the graph; TEAM contract 2), lockstep, calm.  Printed per scenario and in sum:

* **docked safely**: outcome ``docked`` (the judge never saw the hull touch land or a quay);
* **refused correctly**: an infeasible berth refused before anything runs, the refusal
  naming the place (the berth); a feasible one refused counts as a failure;
* **underway clearance**: least hull clearance from land and quays over the steps faster
  than 1 m/s (target >= 5 m);
* **last 50 m**: highest speed within 50 m of the berth (target <= 0.3 m/s);
* **plan**: route planning wall time (``Route.planning_time_s``; for a refusal, the time to
  refuse), planned once more outside the run (target < 0.5 s per map).

Then per berth type (the harbour generator's kinds and, with ``--alongside N``, N cases of
:func:`ship_guidance.quay_generator.generate_alongside`: quay walls, gaps between moored ships,
quay corners, rivers, with ``--alongside-current-mps`` of current along the channel): docked /
correctly refused (the refusal has a **witness that no route exists**: the water at least half
a beam + berth_margin_m from every obstacle, where the hull's centre must stay, does not
connect start and berth) / wrongly refused (a refusal without such a witness) / contact /
other (aborted, time limit), the least hull clearance over the whole run, the median time to
dock and the planning CPU time (the planning thread's, p95 and max).

Targets: 100 % docked safely or refused correctly, refused <= 10 %.  Then South Harbour from
random starts and headings (issue 8: one start in eight hit land).  ``--false-refusals N``:
planning only, N seeded scenes per family where a hull-fitting route is shown to exist
without the planner (src/ship_guidance/test/test_guidance_pure.py's witness: legs and turns checked with the
hull sweeps): one island with a corner beside the straight line from the start to the
approach point, and a lagoon entered through a gap; each must plan (target 0 false refusals).
Run: .venv/bin/python bench/generated_harbours.py [--seeds N] [--first K] [--south-harbour-starts M]
[--alongside N] [--alongside-current-mps V] [--false-refusals N] [--current-mps V] [--wind-mps W]
[--noise [--no-estimator]]   (``--current-mps``: every scenario under a current of V m/s setting
toward a direction drawn from its seed; ``--wind-mps``:
a wind of W m/s from another direction drawn from it; ``--noise``: measurement noise
with the estimator, or without it with ``--no-estimator``)
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

import numpy as np
import yaml

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

from ship_gnc_common.errors import ConfigError  # noqa: E402
from ship_gnc_common.stack_config import node_defaults  # noqa: E402
from ship_gnc_model.hull import HullShape, hull_at, leg_sweeps  # noqa: E402
from ship_gnc_sim.direct import run_direct  # noqa: E402
from ship_guidance import route_witness  # noqa: E402
from ship_guidance.harbour_generator import HullSpec, generate  # noqa: E402
from ship_guidance.harbour_map import map_from_geojson  # noqa: E402
from ship_guidance.hull_sweep import ObstacleIndex  # noqa: E402
from ship_guidance.mission import build_mission  # noqa: E402
from ship_guidance.quay_generator import generate_alongside  # noqa: E402

HULL = HullSpec()  # the ferry (config/vessels/ropax_ferry.yaml) and the default margins

UNDERWAY_MPS = 1.0
FINAL_M = 50.0
GUIDANCE = node_defaults("guidance", Path(__file__).resolve().parent.parent / "config" / "ship_gnc.yaml")


def planning_time(scenario_file: Path) -> tuple[float, float]:
    """(wall, CPU) time (s) the guidance's own planning takes for the scenario (or to refuse it):
    the route's own wall time, and the planning thread's CPU time of the whole mission build."""
    started, cpu = time.perf_counter(), time.thread_time()
    try:
        wall = build_mission({**GUIDANCE, "scenario": str(scenario_file)}, "bench").route.planning_time_s
    except ConfigError:
        wall = time.perf_counter() - started
    return wall, time.thread_time() - cpu


def no_route_witness(harbour, start: tuple[float, float, float], berth: tuple[float, float, float]) -> str:
    """Why no route can exist for the ferry (ship_guidance.route_witness), '' when none is found."""
    return route_witness.no_route_witness(harbour, start, berth, HULL.beam_m, HULL.berth_margin_m)


def metrics(result, berth: tuple[float, float, float], index: ObstacleIndex,
            hull: HullShape) -> tuple[float, float, float]:
    """(least hull clearance while faster than 1 m/s, highest speed within 50 m of the berth,
    least hull clearance over the whole run), from the ground truth of every step."""
    tr = result.trace
    n = min(len(tr.speed_mps), len(tr.truth))
    speed = np.array([math.hypot(u, v) for u, v, _ in tr.speed_mps[:n]])
    truth = np.array(tr.truth[:n])
    fast = np.nonzero(speed > UNDERWAY_MPS)[0]
    underway = math.inf
    if len(fast):
        hulls = np.array([hull_at(hull, *truth[k]) for k in fast], dtype=object)
        underway = float(index.distances(hulls).min())
    near = np.hypot(truth[:, 0] - berth[0], truth[:, 1] - berth[1]) <= FINAL_M
    final = float(speed[near].max()) if near.any() else math.nan
    least = float(index.distances(np.array([hull_at(hull, *p) for p in truth], dtype=object)).min()) if n else math.nan
    return underway, final, least


def disturbances(seed: int, current_mps: float, noise: bool, estimator: bool = True, wind_mps: float = 0.0) -> dict:
    """Scenario overrides: a current of ``current_mps`` setting toward a direction drawn from the
    seed, a wind of ``wind_mps`` from another direction drawn from it, and with ``noise`` the
    measurement noise, the estimator on unless ``estimator`` is False (raw measurements: the
    MPC's increment observer alone filters; none: calm)."""
    over: dict = {}
    if current_mps > 0.0:
        toward = float(np.random.default_rng(seed + 77).uniform(0.0, 360.0))
        over["disturbances"] = {"seed": seed, "current": {"speed_mps": current_mps, "set_toward_deg": toward}}
    if wind_mps > 0.0:
        source = float(np.random.default_rng(seed + 91).uniform(0.0, 360.0))
        over.setdefault("disturbances", {"seed": seed})["wind"] = {"speed_mps": wind_mps, "from_deg": source}
    if noise:
        over.setdefault("disturbances", {"seed": seed})["noise"] = {"enabled": True}
        over["navigation"] = {"estimator.enabled": estimator}
    return over


# an abort is right when the steady thrust the berth pose needs under the case's current and
# wind (Fossen's model of the plant, the ship at rest there) is within this of the abort share
ABORT_JUDGED_SHARE = 0.80


def true_need_share(scenario_file: Path, overrides: dict) -> tuple[float, str]:
    """(largest share of a thrust limit, its DOF) that holding the berth pose at rest needs in
    the plant's own model under the case's disturbances (the plant's settings and disturbance
    process, as the run built them): the abort's ground truth, independent of the thrust
    authority's estimate (bias walks and noise aside)."""
    from ship_gnc_model.dynamics import ShipModel
    from ship_gnc_run.stack import cached_vessel, stack_parameters
    from ship_gnc_sim.direct import merged_scenario_file
    from ship_plant.disturbances import DisturbanceProcess
    from ship_plant.settings import plant_settings

    with tempfile.TemporaryDirectory() as work:  # the merged copy, as run_direct makes it
        path, extra = merged_scenario_file(scenario_file, overrides or None, Path(work))
        params = stack_parameters(path, extra=extra)
    plant = plant_settings(params.plant, str(scenario_file))
    vessel = cached_vessel(params.plant["vessel"])
    env = DisturbanceProcess(plant.disturbances, np.random.default_rng(0)).environment()  # the mean current
    x, y, yaw = params.mission.scenario.berth
    state = np.array([y, x, 0.5 * math.pi - yaw, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])  # NED pose, at rest, no thrust
    accel = ShipModel(vessel).derivative(state, np.zeros(3), env)[3:6]
    need = -vessel.mass_matrix @ accel  # the thrust that makes the acceleration zero
    hi, lo = np.asarray(vessel.thrusters.max_force, float), np.asarray(vessel.thrusters.min_force, float)
    share = [abs(n) / (h if n >= 0.0 else -low) for n, h, low in zip(need.tolist(), hi, lo)]
    worst = int(np.argmax(share))
    return float(share[worst]), ("surge", "sway", "yaw")[worst]


def run_seed(seed: int, tmp: Path, overrides: dict | None = None, g=None) -> dict:
    """One case (``g``: a generated harbour, by default ``generate(seed)``), run to its end."""
    g = g if g is not None else generate(seed)
    map_file = tmp / f"harbour_{g.kind}_{seed}.geojson"
    map_file.write_text(json.dumps(g.geojson))
    scenario_file = tmp / f"scenario_{g.kind}_{seed}.yaml"
    scenario_file.write_text(yaml.safe_dump(g.scenario(map_file.name), sort_keys=False))
    plan_s, plan_cpu_s = planning_time(scenario_file)
    row = {"seed": seed, "kind": g.kind, "feasible": g.feasible, "plan_s": plan_s, "plan_cpu_s": plan_cpu_s}
    started = time.perf_counter()
    harbour = map_from_geojson(g.geojson, str(map_file))
    try:
        result = run_direct(scenario_file, overrides or None)
    except ConfigError as exc:
        text = str(exc)
        row.update(outcome="refused", ok=(not g.feasible) and g.expected_refusal in text, wall_s=0.0,
                   underway_m=math.nan, final_mps=math.nan, least_m=math.nan, note=text.split(": ", 1)[-1][:110],
                   witness=no_route_witness(harbour, g.start, g.berth))
        return row
    underway, final, least = metrics(result, g.berth, ObstacleIndex(harbour), HullShape(HULL.length_m, HULL.beam_m))
    docked = result.outcome == "docked"
    ok, note = docked and g.feasible, ""
    if result.outcome.startswith("aborted"):  # right when the sea really asks that much at the berth
        share, dof = true_need_share(scenario_file, overrides or {})
        ok = g.feasible and share >= ABORT_JUDGED_SHARE
        note = f"the berth needs {100.0 * share:.0f} % of {dof} (plant model)"
    row.update(outcome=result.outcome, ok=ok, underway_m=underway, final_mps=final, least_m=least,
               sim_s=result.sim_s, wall_s=time.perf_counter() - started,
               dock_s=result.report.get("time_to_dock_s"), note=note)
    return row


def south_harbour_starts(count: int) -> None:
    """Issue 8 saw one start in eight in South Harbour hit land: random starts and headings south
    of Suomenlinna, each run to the end."""
    from ship_gnc_common.stack_config import resolve_scenario_file
    from ship_guidance.scenario import load_scenario

    scenario = load_scenario(resolve_scenario_file("south_harbour"))
    index = ObstacleIndex(scenario.harbour)
    hull = HullShape(HULL.length_m, HULL.beam_m)
    rng = np.random.default_rng(2026)
    print(f"\nSouth Harbour, {count} random starts (x -1500..1500 m, y -3000..-1200 m, any heading):")
    rows = []
    for _ in range(count):
        x, y = float(rng.uniform(-1500.0, 1500.0)), float(rng.uniform(-3000.0, -1200.0))
        heading = float(rng.uniform(0.0, 360.0))
        start = {"x_east_m": x, "y_north_m": y, "heading_nautical_deg": heading}
        try:
            result = run_direct("south_harbour", {"start": start})
        except ConfigError as exc:
            print(f"  start ({x:6.0f}, {y:6.0f}) {heading:5.1f} deg: refused: {exc}")
            rows.append(("refused", math.nan, math.nan))
            continue
        underway, final, _ = metrics(result, scenario.berth, index, hull)
        dock = result.report.get("time_to_dock_s")
        print(f"  start ({x:6.0f}, {y:6.0f}) {heading:5.1f} deg: {result.outcome}, underway clearance "
              f"{underway:.1f} m, last 50 m {final:.2f} m/s, docked at {dock if dock is None else round(dock)} s",
              flush=True)
        rows.append((result.outcome, underway, final))
    docked = [r for r in rows if r[0] == "docked"]
    print(f"  docked {len(docked)} of {count}; least underway clearance "
          f"{min((r[1] for r in docked), default=math.nan):.1f} m (target >= 5 m)")


def false_refusals(count: int) -> None:
    """Scenes with a route shown to exist (a witness checked with the hull sweeps, no planner):
    the planner must plan every one.  Two families, each for a one-beam hull and the ferry."""
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "src" / "ship_guidance" / "test"))
    from shapely.geometry import box
    from test_guidance_pure import chain_fits, geojson, land, planner, witness_route

    from ship_guidance.voronoi_planner import PlanningError, plan_route

    def off_box(rect, rng, lo: float, hi: float) -> np.ndarray:
        """A point ``lo..hi`` m straight out from a random side of ``rect``."""
        x0, y0, x1, y1 = rect.bounds
        side, f, d = int(rng.integers(4)), float(rng.uniform()), float(rng.uniform(lo, hi))
        foot = [(x0 + f * (x1 - x0), y0), (x1, y0 + f * (y1 - y0)), (x0 + f * (x1 - x0), y1),
                (x0, y0 + f * (y1 - y0))][side]
        return np.array(foot) + d * np.array([(0, -1), (1, 0), (0, 1), (-1, 0)][side])

    def beside_the_line(rng, s):
        pad = s.hull.turn_radius_m + s.safety_margin_m + 1.0
        w, h = rng.uniform(30.0, 600.0, 2)
        rect = box(-0.5 * w, -0.5 * h, 0.5 * w, 0.5 * h)
        approach, origin = off_box(rect, rng, pad, pad + 800.0), off_box(rect, rng, pad, pad + 2500.0)
        d = (approach - origin) / max(float(np.hypot(*(approach - origin))), 1e-9)
        normal = float(rng.choice([-1.0, 1.0])) * np.array([-d[1], d[0]])
        beside = origin + rng.uniform(0.2, 0.8) * (approach - origin) + rng.uniform(5.0, 80.0) * normal
        corner = np.array([-0.5 * w if normal[0] > 0 else 0.5 * w, -0.5 * h if normal[1] > 0 else 0.5 * h])
        x, y = beside - corner
        rect = box(rect.bounds[0] + x, rect.bounds[1] + y, rect.bounds[2] + x, rect.bounds[3] + y)
        yaw = float(rng.uniform(-math.pi, math.pi))
        berth = approach + s.approach_distance_m * np.array([math.cos(yaw), math.sin(yaw)])
        harbour = map_from_geojson(geojson([land(rect)]), "island")
        start = (float(origin[0]), float(origin[1]), float(rng.uniform(-math.pi, math.pi)))
        berth = (float(berth[0]), float(berth[1]), yaw)
        return harbour, start, berth, witness_route(harbour, start, berth, s) is not None

    def lagoon(rng, s):
        room = s.hull.turn_radius_m + s.safety_margin_m + 1.0
        half, wall = rng.uniform(3.0 * room, 6.0 * room + 400.0), rng.uniform(20.0, 100.0)
        gap = rng.uniform(2.0 * s.required_clearance_m + 2.0, 6.0 * room)
        gx = rng.uniform(-half + 0.5 * gap + 1.0, half - 0.5 * gap - 1.0)
        ring = box(-half - wall, -half - wall, half + wall, half + wall).difference(box(-half, -half, half, half))
        ring = ring.difference(box(gx - 0.5 * gap, -half - wall - 1.0, gx + 0.5 * gap, -half + 1.0))
        harbour = map_from_geojson(geojson([land(ring, "lagoon")]), "lagoon")
        yaw = float(rng.uniform(-math.pi, math.pi))
        approach = rng.uniform(-half + room, half - room, 2)
        berth = approach + s.approach_distance_m * np.array([math.cos(yaw), math.sin(yaw)])
        start = (float(rng.uniform(-2000.0, 2000.0)), float(-half - wall - room - rng.uniform(0.0, 1000.0)),
                 float(rng.uniform(-math.pi, math.pi)))
        berth = (float(berth[0]), float(berth[1]), yaw)
        index = ObstacleIndex(harbour)
        gate = [np.array(start[:2]), np.array([gx, -half - wall - room]), np.array([gx, -half + room]), approach]
        leg = leg_sweeps(s.hull, approach, np.array(berth[:2]), np.array([yaw]))  # the approach leg and berth
        fits = (not harbour.is_on_land(*berth[:2]) and index.distances(leg)[0] >= s.berth_margin_m
                and chain_fits(index, gate, start[2], yaw, s))
        return harbour, start, berth, fits

    print(f"\nFalse refusals: {count} seeded scenes per family; a witness route (no planner) shows a route exists")
    print(f"{'family':26} {'hull':>6} {'witness':>8} {'planned':>8} {'false refusals':>15} {'plan median':>12} "
          f"{'max':>8}")
    for name, family in (("island beside the line", beside_the_line), ("lagoon through a gap", lagoon)):
        for length in (0.0, HULL.length_m):
            s = planner(length, approach_distance_m=100.0 if length == 0.0 else HULL.approach_distance_m)
            rng = np.random.default_rng(8)
            shown = planned = 0
            times: list[float] = []
            for _ in range(count):
                harbour, start, berth, exists = family(rng, s)
                if not exists:
                    continue
                shown += 1
                started = time.perf_counter()
                try:
                    plan_route(harbour, start, berth, s)
                    planned += 1
                except PlanningError as exc:
                    print(f"  FALSE REFUSAL {name}, hull {s.hull.length_m:.0f} m: {exc}")
                times.append(time.perf_counter() - started)
            print(f"{name:26} {s.hull.length_m:4.0f} m {shown:8d} {planned:8d} {shown - planned:15d} "
                  f"{np.median(times) * 1e3:9.0f} ms {max(times) * 1e3:5.0f} ms", flush=True)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=55)
    parser.add_argument("--first", type=int, default=0)
    parser.add_argument("--south-harbour-starts", type=int, default=8)
    parser.add_argument("--false-refusals", type=int, default=0, help="scenes per family (planning only)")
    parser.add_argument("--alongside", type=int, default=0,
                        help="also this many alongside cases (quay_generator: walls, gaps, corners, rivers)")
    parser.add_argument("--alongside-current-mps", type=float, default=0.0,
                        help="alongside cases: the largest current along the quay or channel")
    parser.add_argument("--current-mps", type=float, default=0.0,
                        help="a current of this speed toward a direction drawn per seed (default calm)")
    parser.add_argument("--wind-mps", type=float, default=0.0,
                        help="a wind of this speed from a direction drawn per seed (default calm)")
    parser.add_argument("--noise", action="store_true", help="measurement noise on, with the estimator")
    parser.add_argument("--no-estimator", action="store_true", help="with --noise: the estimator off (raw)")
    args = parser.parse_args()
    if args.false_refusals:
        false_refusals(args.false_refusals)
    rows = []
    if args.seeds:
        print(f"{'seed':>4} {'berth':17} {'outcome':10} {'right':5} {'underway >1 m/s':>16} {'last 50 m':>10} "
              f"{'docked at':>9} {'plan':>7} {'wall':>6}  note")
    with tempfile.TemporaryDirectory(prefix="generated_harbours_") as tmp:
        for seed in range(args.first, args.first + args.seeds):
            row = run_seed(seed, Path(tmp), disturbances(seed, args.current_mps, args.noise, not args.no_estimator,
                                                          args.wind_mps))
            rows.append(row)
            print_row(row)
        for seed in range(args.first, args.first + args.alongside):
            g, dist = generate_alongside(seed, HULL, None, args.alongside_current_mps)
            over = disturbances(seed, 0.0, args.noise, not args.no_estimator, args.wind_mps)
            if dist:
                over.setdefault("disturbances", {"seed": seed}).update(dist)
            row = run_seed(seed, Path(tmp), over, g)
            rows.append(row)
            print_row(row)
    n = len(rows)
    if n:
        summary(rows)
        by_type(rows)
    if args.south_harbour_starts:
        south_harbour_starts(args.south_harbour_starts)


def print_row(row: dict) -> None:
    """One case, as it completes."""
    dock = f"{row['dock_s']:.0f} s" if row.get("dock_s") is not None else "-"
    note = row["note"] + (f" [witness: {row['witness']}]" if row.get("witness") else "")
    print(f"{row['seed']:4d} {row['kind']:17} {row['outcome']:10} {'yes' if row['ok'] else 'NO':5} "
          f"{row['underway_m']:14.1f} m {row['final_mps']:8.2f} m/s {dock:>9} {row['plan_s'] * 1e3:4.0f} ms "
          f"{row['wall_s']:5.1f}s  {note}", flush=True)


def by_type(rows: list[dict]) -> None:
    """Per berth type: docked / correctly refused (with a witness that no route exists) / wrongly
    refused (no witness) / contact / other, least hull clearance, time to dock, planning CPU."""
    kinds: dict[str, list[dict]] = {}
    for r in rows:
        kinds.setdefault(r["kind"], []).append(r)
    kinds["all"] = rows
    print(f"\n{'berth type':17} {'cases':>5} {'docked':>6} {'refused ok':>10} {'wrongly':>7} {'contact':>7} "
          f"{'other':>5} {'least m':>7} {'dock med s':>10} {'plan CPU p95':>12} {'max':>6}")
    for kind, rs in kinds.items():
        docked = [r for r in rs if r["outcome"] == "docked"]
        refused = [r for r in rs if r["outcome"] == "refused"]
        right = sum(bool(r.get("witness")) for r in refused)
        contact = sum(r["outcome"].startswith("collision") for r in rs)
        other = len(rs) - len(docked) - len(refused) - contact
        least = min((r["least_m"] for r in rs if math.isfinite(r.get("least_m", math.nan))), default=math.nan)
        dock = np.median([r["dock_s"] for r in docked if r.get("dock_s") is not None]) if docked else math.nan
        cpu = [r["plan_cpu_s"] for r in rs]
        print(f"{kind:17} {len(rs):5d} {len(docked):6d} {right:10d} {len(refused) - right:7d} {contact:7d} "
              f"{other:5d} {least:7.1f} {dock:10.0f} {np.percentile(cpu, 95):11.2f}s {max(cpu):5.2f}s")
    print("refused ok: refused with a witness that no route exists (the water half a beam + berth_margin_m clear of "
          "every obstacle does not connect start and berth); wrongly: refused without one")


def summary(rows: list[dict]) -> None:
    """The generated scenarios in sum, beside the targets."""
    n = len(rows)
    docked = [r for r in rows if r["outcome"] == "docked"]
    refused = [r for r in rows if r["outcome"] == "refused"]
    kinds = Counter(r["outcome"].split(":")[0] for r in rows)
    print(f"\noutcomes: {dict(kinds)}; contacts with land or a quay: {kinds.get('collision', 0)} (target 0)")
    right = sum(r["ok"] for r in rows)
    under = [r["underway_m"] for r in docked if math.isfinite(r["underway_m"])]
    final = [r["final_mps"] for r in docked if math.isfinite(r["final_mps"])]
    aborted = [r for r in rows if r["outcome"].startswith("aborted")]
    print(f"\n{n} generated scenarios: docked safely {len(docked)}, refused {len(refused)} "
          f"({100.0 * len(refused) / n:.0f} %, target <= 10 %), aborted {len(aborted)} (right: the berth needs "
          f">= {100 * ABORT_JUDGED_SHARE:.0f} % of a limit in the plant's model: {sum(r['ok'] for r in aborted)}); "
          f"right (docked safely, refused or aborted correctly) {right} = {100.0 * right / n:.0f} % (target 100 %)")
    if under:
        print(f"underway hull clearance (> 1 m/s) over docked runs: min {min(under):.1f} m, median "
              f"{np.median(under):.1f} m; runs below 5 m: {sum(u < 5.0 for u in under)} (target 0)")
    if final:
        # four decimals: a run a hair over the target (0.30004 m/s) is counted above it, and a
        # maximum printed as "0.30" beside that count read as a miscount
        print(f"speed within 50 m of the berth: max {max(final):.4f} m/s, median {np.median(final):.4f} m/s; "
              f"runs above 0.3 m/s: {sum(f > 0.3 for f in final)} (target 0)")
    planned = [r["plan_s"] for r in rows if r["outcome"] != "refused"]
    refusing = [r["plan_s"] for r in refused]
    if planned:
        print(f"route planning (wall, load-dependent): median {np.median(planned) * 1e3:.0f} ms, max "
              f"{max(planned) * 1e3:.0f} ms (target < 500 ms); refusals (map loading included) at most "
              f"{max(refusing, default=0.0) * 1e3:.0f} ms; load average {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
