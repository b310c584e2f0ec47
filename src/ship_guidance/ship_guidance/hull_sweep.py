"""Clearance of the hull's swept areas from land and quays. No ROS.

The outline and the areas it sweeps along a route (legs and turns) are the vessel model's
(:mod:`ship_gnc_model.hull`); here they meet the map.  Clearances are exact shapely distances
to every obstacle part (land polygons and quay lines) through an STRtree; an area that
overlaps land has clearance 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Point
from shapely.ops import nearest_points

from ship_guidance.harbour_map import HarbourMap, as_polygons


@dataclass(frozen=True)
class Clearance:
    """Distance of an area from the nearest obstacle, and where that obstacle is."""

    distance_m: float
    obstacle_xy: tuple[float, float]


class ObstacleIndex:
    """Land polygons and quay lines of a map in an STRtree, for exact vectorised distances."""

    def __init__(self, harbour: HarbourMap) -> None:
        parts = [*as_polygons(harbour.land), *[q for q in harbour.quays if not q.is_empty]]
        self.parts = np.array(parts, dtype=object)
        self.tree = shapely.STRtree(self.parts) if parts else None

    def distances(self, areas: np.ndarray) -> np.ndarray:
        """Distance (m) of each area from the nearest obstacle part (0 when touching)."""
        areas = np.atleast_1d(np.asarray(areas, dtype=object))
        if self.tree is None or not len(areas):
            return np.full(len(areas), math.inf)
        idx, dist = self.tree.query_nearest(areas, return_distance=True, all_matches=False)
        out = np.full(len(areas), math.inf)
        np.minimum.at(out, idx[0], dist)
        return out

    def nearest(self, area: shapely.Geometry) -> Clearance:
        """Distance and the nearest obstacle point of one area (for messages)."""
        if self.tree is None:
            return Clearance(math.inf, (math.nan, math.nan))
        j = int(self.tree.query_nearest(area)[0])
        part = self.parts[j]
        p = nearest_points(area, part)[1]
        return Clearance(float(area.distance(part)), (float(p.x), float(p.y)))


def describe(point_xy: tuple[float, float] | np.ndarray) -> str:
    """'(x, y)' rounded to metres, for messages."""
    p = Point(float(point_xy[0]), float(point_xy[1]))
    return f"({p.x:.0f}, {p.y:.0f})"
