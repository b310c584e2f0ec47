"""Benchmark: route planning time per map (Voronoi diagram, clearance filter, Dijkstra).

For each scenario in config/scenarios: the median and max wall time of plan_route over
several repetitions, the number of boundary samples, Voronoi vertices and kept edges, and
the route's hull clearance (its legs' and turns' swept areas); then the planning time of
ten generated harbours (ship_guidance.harbour_generator).  The baseline in the same run is the same planning with
twice the boundary sampling density (half the spacing), to show how the cost scales.  Then large
maps (issue 21): generated fjords 20-50 km long with narrows and long banks
(ship_guidance.quay_generator.generate_fjord), each planned with its alongside berth at the
head; the planning thread's CPU time p50 / p95 (target p95 <= 2 s) and whether any refused
(every one is feasible by construction; the budget is raised so that it cannot be the reason).
Each is planned twice in the same run: as configured (band planning: a coarse route, the fine
graph in a band around it) and, as the baseline, with the whole map's fine graph
(band_above_samples 0); the ratio of their CPU times is the speed-up.
Run: make bench  (or .venv/bin/python bench/route_planning.py [--large N])
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

from ship_gnc_common.stack_config import node_defaults  # noqa: E402
from ship_gnc_model.vessel import load_vessel  # noqa: E402
from ship_guidance.berthing import plan_berthing  # noqa: E402
from ship_guidance.harbour_generator import generate  # noqa: E402
from ship_guidance.harbour_map import map_from_geojson  # noqa: E402
from ship_guidance.quay_generator import generate_fjord  # noqa: E402
from ship_guidance.scenario import load_scenario  # noqa: E402
from ship_guidance.settings import guidance_settings, planner_settings  # noqa: E402
from ship_guidance.voronoi_planner import PlanningError, plan_route, sample_boundaries  # noqa: E402

CPU: list[float] = []  # process CPU seconds of each timed plan (less disturbed by a loaded machine)


def timed(harbour, scenario, settings, repeats: int):
    times, route = [], None
    for _ in range(repeats):
        start, cpu = time.perf_counter(), time.process_time()
        route = plan_route(harbour, scenario.start, scenario.berth, settings)
        times.append(time.perf_counter() - start)
        CPU.append(time.process_time() - cpu)
    return np.array(times), route


def large_maps(count: int) -> None:
    """Fjords of 20, 35 and 50 km (``count`` of each): planning CPU time of the thread, p50 / p95."""
    defaults = node_defaults("guidance", REPO / "config" / "ship_gnc.yaml")
    vessel = load_vessel(REPO / "config" / "vessels" / "ropax_ferry.yaml")
    settings = dataclasses.replace(planner_settings(defaults, vessel.beam_m, "bench", vessel.length_m),
                                   planning_time_budget_s=600.0)  # a guard only: never the reason here
    berthing = guidance_settings(defaults, "bench").berthing
    whole = dataclasses.replace(settings, band_above_samples=0)
    print(f"\nlarge maps: {count} generated fjords each of 20, 35 and 50 km (narrows 2.2-3 turn diameters wide)")
    print(f"{'length':>7} {'maps':>5} {'refused':>8} {'in band':>8} {'CPU p50':>8} {'CPU p95':>8} {'CPU max':>8} "
          f"{'route km':>9} {'whole p50':>10} {'whole p95':>10} {'ratio p50':>10} {'longer':>7}")
    every = []
    for length in (20_000.0, 35_000.0, 50_000.0):
        cpu, base, refused, routes, banded, longer = [], [], 0, [], 0, []
        for seed in range(count):
            g = generate_fjord(seed, length)
            harbour = map_from_geojson(g.geojson, f"fjord {seed}")
            lengths = []
            for run, times in ((settings, cpu), (whole, base)):
                started = time.thread_time()
                try:
                    route = plan_berthing(harbour, g.start, g.berth, run, berthing)
                    lengths.append(route.length_m)
                    banded += run is settings and route.planned_in == "band"
                except PlanningError as exc:
                    refused += run is settings
                    print(f"  REFUSED fjord {seed} ({length / 1e3:.0f} km, {'band' if run is settings else 'whole'}): "
                          f"{exc}")
                times.append(time.thread_time() - started)
            if len(lengths) == 2:
                routes.append(lengths[0] / 1e3)
                longer.append(lengths[0] / lengths[1] - 1.0)
        every += cpu
        print(f"{length / 1e3:5.0f} km {count:5d} {refused:8d} {banded:8d} {np.percentile(cpu, 50):7.2f}s "
              f"{np.percentile(cpu, 95):7.2f}s {max(cpu):7.2f}s {np.median(routes) if routes else math.nan:9.1f} "
              f"{np.percentile(base, 50):9.2f}s {np.percentile(base, 95):9.2f}s "
              f"{np.median(np.array(base) / np.array(cpu)):9.1f}x {100 * max(longer, default=math.nan):6.1f}%")
    print(f"all large maps: CPU p95 {np.percentile(every, 95):.2f} s (target <= 2 s), load average "
          f"{os.getloadavg()[0]:.1f}; whole: the whole map's fine graph (band_above_samples 0) in the same run; "
          "ratio: whole / band CPU per map; longer: the band route's length over the whole map's, largest")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--large", type=int, default=5, help="fjords per length (0: none)")
    parser.add_argument("--large-only", action="store_true", help="only the large maps")
    args = parser.parse_args()
    if not args.large_only:
        small_maps()
    if args.large:
        large_maps(args.large)


def small_maps() -> None:
    defaults = node_defaults("guidance", REPO / "config" / "ship_gnc.yaml")
    rows: list[float] = []
    print(f"{'scenario':18} {'samples':>8} {'vertices':>9} {'kept':>6} {'median':>9} {'max':>9} "
          f"{'2x density':>11} {'ratio':>6} {'hull clearance':>15} {'CPU':>9}")
    for path in sorted((REPO / "config" / "scenarios").glob("*.yaml")):
        scenario = load_scenario(path)
        vessel = load_vessel(REPO / "config" / "vessels" / f"{scenario.vessel}.yaml")
        params = {**defaults, **scenario.guidance_overrides}
        settings = planner_settings(params, vessel.beam_m, "bench", vessel.length_m)
        CPU.clear()
        times, route = timed(scenario.harbour, scenario, settings, 5)
        rows.append(np.median(times))
        cpu_ms = np.median(CPU) * 1e3
        dense = dataclasses.replace(settings, sample_spacing_m=0.5 * settings.sample_spacing_m)
        dense_times, _ = timed(scenario.harbour, scenario, dense, 3)
        samples = len(sample_boundaries(scenario.harbour, settings.sample_spacing_m))
        print(f"{scenario.name:18} {samples:8d} {route.voronoi_vertices:9d} {route.kept_edges:6d} "
              f"{np.median(times) * 1e3:7.0f} ms {times.max() * 1e3:7.0f} ms {np.median(dense_times) * 1e3:8.0f} ms "
              f"{np.median(dense_times) / np.median(times):5.1f}x {route.hull_clearance_m:11.1f} m {cpu_ms:7.0f} ms")
    vessel = load_vessel(REPO / "config" / "vessels" / "ropax_ferry.yaml")
    base = planner_settings(defaults, vessel.beam_m, "bench", vessel.length_m)
    generated = []
    CPU.clear()
    for seed in range(10):  # generated harbours (harbour_generator), every berth type
        g = generate(seed)
        if not g.feasible:
            continue
        harbour = map_from_geojson(g.geojson, f"generated {seed}")
        settings = dataclasses.replace(base, approach=g.approach, approach_distance_m=g.approach_length_m)
        start, cpu = time.perf_counter(), time.process_time()
        plan_route(harbour, g.start, g.berth, settings)
        generated.append(time.perf_counter() - start)
        CPU.append(time.process_time() - cpu)
    generated = np.array(generated)
    generated_cpu = np.array(CPU[-len(generated):])
    print(f"generated harbours ({len(generated)}): CPU median {np.median(generated_cpu) * 1e3:.0f} ms, max "
          f"{generated_cpu.max() * 1e3:.0f} ms; wall median {np.median(generated) * 1e3:.0f} ms, max "
          f"{generated.max() * 1e3:.0f} ms; config maps median {np.median(rows) * 1e3:.0f} ms "
          "(target < 500 ms per map)")


if __name__ == "__main__":
    main()
