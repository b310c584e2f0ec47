"""Limits on the route planner's work, checked before it runs (no planning on a hostile input).

The Voronoi planner samples every land ring and quay every ``sample_spacing_m`` and a frame
around the scene (map, start and berth grown by ``frame_padding_m``) every 4 spacings; its
time and memory grow with that point count (about 60 us per point here, 2 cores).  A
spacing of 1e-6 m would ask for ~10^10 points (tens of GiB); this refuses it in
microseconds, naming the parameter, the count, the limit and the smallest spacing that fits.
"""

from __future__ import annotations

import math

import numpy as np

from ship_gnc_common.errors import ConfigError
from ship_guidance.harbour_map import HarbourMap, as_polygons
from ship_guidance.voronoi_planner import sea_join

MAX_VORONOI_POINTS = 100_000  # ~6 s of planning; the maps in config/ need 2 500-7 200 at 10 m


def voronoi_points(harbour: HarbourMap, start: tuple[float, ...], berth: tuple[float, ...],
                   spacing_m: float, padding_m: float) -> float:
    """How many points the planner's diagram would have (boundary samples + frame)."""
    lengths = []
    for poly in as_polygons(harbour.land):
        lengths.append(poly.exterior.length)
        lengths.extend(ring.length for ring in poly.interiors)
    lengths.extend(q.length for q in harbour.quays)
    samples = sum(max(math.ceil(length / spacing_m), 1) for length in lengths)
    join = sea_join(harbour, np.asarray(start[:2], dtype=float), np.asarray(berth[:2], dtype=float), padding_m)
    if join is not None:  # the diagram is built from where the open-sea leg joins the map
        start = (float(join[0]), float(join[1]))
    min_x, min_y, max_x, max_y = harbour.bounds
    width = max(max_x, start[0], berth[0]) - min(min_x, start[0], berth[0]) + 2.0 * padding_m
    height = max(max_y, start[1], berth[1]) - min(min_y, start[1], berth[1]) + 2.0 * padding_m
    frame = max(2.0 * (width + height) / (4.0 * spacing_m), 8.0)
    return float(samples + frame)


def check_planner_work(harbour: HarbourMap, start: tuple[float, ...], berth: tuple[float, ...],
                       spacing_m: float, padding_m: float, source: str, key: str) -> None:
    """Refuse planner settings that would need more than :data:`MAX_VORONOI_POINTS` points."""
    if not (math.isfinite(spacing_m) and spacing_m > 0.0 and math.isfinite(padding_m) and padding_m >= 0.0):
        raise ConfigError(source, key, f"sample spacing {spacing_m!r} m and frame padding {padding_m!r} m "
                                       "must be finite, > 0 and >= 0")
    points = voronoi_points(harbour, start, berth, spacing_m, padding_m)
    if points <= MAX_VORONOI_POINTS:
        return
    # points scale as 1/spacing (bar the per-ring minimum of one): the smallest spacing that fits
    fitting = spacing_m * points / MAX_VORONOI_POINTS
    raise ConfigError(source, key, f"{spacing_m:.3g} m gives {points:.3g} Voronoi points, more than the limit "
                                   f"of {MAX_VORONOI_POINTS}: accepted >= {fitting:.3g} m for this map and "
                                   f"frame_padding_m {padding_m:g} m")
