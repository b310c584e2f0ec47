"""Benchmark: route planning time per map (Voronoi diagram, clearance filter, Dijkstra).

For each scenario in config/scenarios: the median and max wall time of plan_route over
several repetitions, the number of boundary samples, Voronoi vertices and kept edges, and
the route's hull clearance (its legs' and turns' swept areas); then the planning time of
ten generated harbours (ship_guidance.harbour_generator).  The baseline in the same run is the same planning with
twice the boundary sampling density (half the spacing), to show how the cost scales.
Run: make bench  (or .venv/bin/python bench/route_planning.py)
"""

from __future__ import annotations

import dataclasses
import os
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

from ship_gnc_common.stack_config import node_defaults  # noqa: E402
from ship_gnc_model.vessel import load_vessel  # noqa: E402
from ship_guidance.harbour_generator import generate  # noqa: E402
from ship_guidance.harbour_map import map_from_geojson  # noqa: E402
from ship_guidance.scenario import load_scenario  # noqa: E402
from ship_guidance.settings import planner_settings  # noqa: E402
from ship_guidance.voronoi_planner import plan_route, sample_boundaries  # noqa: E402

CPU: list[float] = []  # process CPU seconds of each timed plan (less disturbed by a loaded machine)


def timed(harbour, scenario, settings, repeats: int):
    times, route = [], None
    for _ in range(repeats):
        start, cpu = time.perf_counter(), time.process_time()
        route = plan_route(harbour, scenario.start, scenario.berth, settings)
        times.append(time.perf_counter() - start)
        CPU.append(time.process_time() - cpu)
    return np.array(times), route


def main() -> None:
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
