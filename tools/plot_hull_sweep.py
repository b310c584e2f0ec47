"""Writes docs/hull_swept_route.png: a planned route's hull sweeps in a tight basin.

A generated harbour (``harbour_generator``, seed 14, berth at the end of a basin 2.3 beams
wide): every leg's and turn's swept area with the land and quays, the ferry's outline at
the berth, and the clearance of the narrowest piece.  Run: .venv/bin/python tools/plot_hull_sweep.py
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ship_gnc_common.stack_config import node_defaults  # noqa: E402
from ship_guidance.harbour_generator import generate  # noqa: E402
from ship_guidance.harbour_map import as_polygons, map_from_geojson  # noqa: E402
from ship_guidance.settings import planner_settings  # noqa: E402
from ship_guidance.voronoi_planner import plan_route, route_sweep_areas  # noqa: E402

OUT = Path(__file__).resolve().parent.parent / "docs" / "hull_swept_route.png"


def main() -> None:
    g = generate(14, kind="basin_end")
    harbour = map_from_geojson(g.geojson, "generated 14")
    s = planner_settings(node_defaults("guidance"), 28.0, "plot", 180.0)
    s = dataclasses.replace(s, approach=g.approach, approach_distance_m=g.approach_length_m)
    route = plan_route(harbour, g.start, g.berth, s)
    fig, axes = plt.subplots(1, 2, figsize=(13, 6.5))
    for ax, zoom in zip(axes, (None, 380.0)):
        for poly in as_polygons(harbour.land):
            ax.fill(*poly.exterior.xy, color="#d8c8a0", lw=0)
            for ring in poly.interiors:
                ax.fill(*ring.xy, color="white", lw=0)
        for quay in harbour.quays:
            ax.plot(*quay.xy, color="k", lw=1.2)
        for kind, area, _ in route_sweep_areas(route, s):
            color = {"leg": "#3a7bd5", "turn": "#e07b39", "berth": "#c0392b"}[kind]
            for part in getattr(area, "geoms", [area]):
                ax.fill(*part.exterior.xy, color=color, alpha=0.35 if kind != "berth" else 0.8, lw=0.4)
        pts = route.points
        ax.plot(pts[:, 0], pts[:, 1], "k--", lw=0.8)
        ax.plot(pts[:, 0], pts[:, 1], "ko", ms=3)
        ax.set_aspect("equal")
        if zoom:
            bx, by = g.berth[:2]
            ax.set_xlim(bx - zoom, bx + zoom)
            ax.set_ylim(by - zoom, by + zoom)
            ax.set_title("the basin: approach leg (berth margin) and the line-up turn outside (safety margin)",
                         fontsize=9)
        else:
            ax.set_title(f"generated harbour 14: route {route.length_m:.0f} m, hull clearance "
                         f"{route.hull_clearance_m:.1f} m (legs, turns), approach "
                         f"{route.approach_hull_clearance_m:.1f} m", fontsize=9)
    fig.suptitle("Hull-swept route (blue: legs, orange: turns about the pivot, red: the hull at the berth)")
    fig.tight_layout()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT, dpi=90)
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
