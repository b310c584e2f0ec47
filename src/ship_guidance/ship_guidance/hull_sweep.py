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


CHAIN_VERTICES = 16  # the land's boundary is indexed in chains of this many vertices


def boundary_chains(lines: list, size: int = CHAIN_VERTICES) -> list:
    """Every line (a ring or a quay) as consecutive chains of ``size`` vertices sharing their
    end vertices: together exactly the line's segments, so the nearest chain's distance is
    the line's distance, bit for bit (the same segments, the same arithmetic)."""
    out = []
    for line in lines:
        coords = shapely.get_coordinates(line)
        if len(coords) < 2:
            continue
        starts = range(0, len(coords) - 1, size - 1)
        out.extend(shapely.linestrings(coords[i:i + size]) for i in starts)
    return out


class ObstacleIndex:
    """Land and quays of a map for exact vectorised distances, in time that grows with the
    log of the vertex count: the boundary (every land ring, every quay) in an STRtree of
    short chains, and the land (prepared) for what lies on it.  An area's distance to the
    obstacles is 0 where it touches the land, else its distance to the nearest chain.  (The
    land as whole polygons made each nearest query cost every vertex of the island it found:
    a valid 150,000-vertex island did not plan in 300 s, issue 18.)"""

    def __init__(self, harbour: HarbourMap) -> None:
        polygons = as_polygons(harbour.land)
        rings = [ring for poly in polygons for ring in (poly.exterior, *poly.interiors)]
        quays = [q for q in harbour.quays if not q.is_empty]
        self.parts = np.array(boundary_chains(rings + quays), dtype=object)
        self.tree = shapely.STRtree(self.parts) if len(self.parts) else None
        self.land = harbour.land if polygons else None
        if self.land is not None:
            shapely.prepare(self.land)

    def distances(self, areas: np.ndarray) -> np.ndarray:
        """Distance (m) of each area from the nearest obstacle (0 when touching or on land)."""
        areas = np.atleast_1d(np.asarray(areas, dtype=object))
        if self.tree is None or not len(areas):
            return np.full(len(areas), math.inf)
        out = np.full(len(areas), math.inf)
        # on (or inside) the land: 0, without the nearest search (a long leg across a bend touches
        # hundreds of chains, and the search would measure each of them to find the same 0)
        off = ~shapely.intersects(self.land, areas) if self.land is not None else np.ones(len(areas), dtype=bool)
        out[~off] = 0.0
        if off.any():
            rest = np.nonzero(off)[0]
            idx, dist = self.tree.query_nearest(areas[rest], return_distance=True, all_matches=False)
            np.minimum.at(out, rest[idx[0]], dist)
        return out

    def nearest(self, area: shapely.Geometry) -> Clearance:
        """Distance and the nearest obstacle point of one area (for messages)."""
        if self.tree is None:
            return Clearance(math.inf, (math.nan, math.nan))
        j = int(self.tree.query_nearest(area)[0])
        part = self.parts[j]
        p = nearest_points(area, part)[1]
        if self.land is not None and shapely.intersects(self.land, area):
            return Clearance(0.0, (float(p.x), float(p.y)))
        return Clearance(float(area.distance(part)), (float(p.x), float(p.y)))


def _one_point(areas: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(which areas, one vertex of each): the first coordinate of every non-empty geometry."""
    coords, index = shapely.get_coordinates(areas, return_index=True)
    owner, first = np.unique(index, return_index=True)
    return owner, coords[first]


def describe(point_xy: tuple[float, float] | np.ndarray) -> str:
    """'(x, y)' rounded to metres, for messages."""
    p = Point(float(point_xy[0]), float(point_xy[1]))
    return f"({p.x:.0f}, {p.y:.0f})"


def excess_outside(area: shapely.Geometry, hulls: np.ndarray) -> np.ndarray:
    """How far the farthest vertex of each hull (an object array of polygons) lies outside
    ``area`` (m; 0 inside): the flown hull against the water a route check swept
    (``voronoi_planner.route_sweep_areas``), issue 21 item 2."""
    coords, owner = shapely.get_coordinates(hulls, return_index=True)
    d = shapely.distance(area, shapely.points(coords))
    out = np.zeros(len(hulls))
    np.maximum.at(out, owner, d)
    return out
