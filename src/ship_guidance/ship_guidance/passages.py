"""The free width of the water a route passes through, for the speed schedule. No ROS.

The free width at a route point is the distance to the first obstacle to port plus the
distance to the first obstacle to starboard. Both are measured along the normal to the
route, out to ``reach_m``. Open water on one side counts as the reach. A bridge opening, a
narrows or a canal then shows as a stretch of small width, and the speed schedule slows the
ship there (``speed.narrow_*``). The default threshold of three beams is an estimate anchored
on PIANC's concept design of a one-way channel (PIANC Report 121, 2014, "Harbour approach
channels design guidelines"). That method builds the width from a basic manoeuvring lane of
about 1.3-1.8 beams, by manoeuvrability, plus additions for speed, wind and current, plus a
bank clearance on each side of a fraction of a beam up to about one beam. For a slow ship
in sheltered water that totals about 2.5-3 beams, and the default takes the upper end.

Two more rules size a passage to the ship (docs/berthing.md gives the numbers and their sources):

* **a clearance that grows with speed**: at speed ``v`` the hull keeps ``k * beam * v`` to the
  nearer side (``passage.clearance_beams_per_mps`` = k), so the schedule's limit at a route point
  is ``side clearance / (k * beam)`` (:func:`clearance_speed_limits`);
* **a least width**: a route through a passage narrower than ``passage.min_width_beams`` beams
  (free width across the route) is re-planned round it and, where no route avoids it, refused
  with the passage named (:func:`narrowest_passage`).  The berthing stretch (within
  ``slow_zone_m`` of the berth, and of the start, where the ship is at rest) is left out: a
  slip or a basin end is as narrow as its berth, and the berth margin rules there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString

from ship_guidance.hull_sweep import ObstacleIndex


def free_widths(index: ObstacleIndex, xy: np.ndarray, headings: np.ndarray, reach_m: float) -> np.ndarray:
    """Free width (m) across the route at each point ``xy`` (k x 2), the route heading ``headings`` (k).

    Points on land get width 0.
    """
    return side_distances(index, xy, headings, reach_m).sum(axis=1)


def side_distances(index: ObstacleIndex, xy: np.ndarray, headings: np.ndarray, reach_m: float) -> np.ndarray:
    """(to port, to starboard) distance (m, k x 2) from each route point to the first obstacle
    along the normal to the route, up to ``reach_m``; 0 both ways for points on land."""
    xy = np.atleast_2d(np.asarray(xy, dtype=float))
    k = len(xy)
    if index.tree is None or not k:
        return np.full((k, 2), reach_m)
    normal = np.stack([-np.sin(headings), np.cos(headings)], axis=1)
    out = np.zeros((k, 2))
    for column, sign in enumerate((1.0, -1.0)):
        ends = xy + sign * reach_m * normal
        rays = shapely.linestrings(np.stack([xy, ends], axis=1))
        ray_idx, part_idx = index.tree.query(rays, predicate="intersects")
        side = np.full(k, reach_m)
        if len(ray_idx):
            hits = shapely.intersection(rays[ray_idx], index.parts[part_idx])
            d = shapely.distance(shapely.points(xy[ray_idx]), hits)
            np.minimum.at(side, ray_idx, np.where(np.isfinite(d), d, reach_m))
        out[:, column] = side
    if index.land is not None:
        out[shapely.contains_xy(index.land, xy[:, 0], xy[:, 1])] = 0.0
    return out


def clearance_speed_limits(sides: np.ndarray, beam_m: float, clearance_beams_per_mps: float) -> np.ndarray:
    """The speed (m/s) at which the clearance the hull needs, ``k * beam * v``, equals the room
    between the hull's side and the nearer obstacle (``sides``: :func:`side_distances`); inf
    where the rule is off (k = 0)."""
    if clearance_beams_per_mps <= 0.0 or beam_m <= 0.0:
        return np.full(len(sides), math.inf)
    room = np.maximum(np.min(sides, axis=1) - 0.5 * beam_m, 0.0)
    return room / (clearance_beams_per_mps * beam_m)


@dataclass(frozen=True)
class Passage:
    """The narrowest place of a route (outside the berthing stretch): where and how wide."""

    xy: tuple[float, float]
    width_m: float
    along_m: float  # distance along the route from the start
    heading_rad: float = 0.0  # the route's heading there (ENU)
    port_m: float = 0.0  # from the route point to the first obstacle to port ...
    starboard_m: float = 0.0  # ... and to starboard, across the route

    def barrier(self, overlap_m: float = 2.0) -> LineString:
        """A line across the passage from bank to bank (``overlap_m`` into each): closes it to a re-plan."""
        normal = np.array([-math.sin(self.heading_rad), math.cos(self.heading_rad)])
        p = np.array(self.xy)
        return LineString([p + (self.port_m + overlap_m) * normal, p - (self.starboard_m + overlap_m) * normal])


def narrowest_passage(index: ObstacleIndex, points: np.ndarray, reach_m: float, exempt_m: float,
                      step_m: float = 5.0, sideways_from_m: float = math.inf) -> Passage | None:
    """The point of the route ``points`` (start ... berth, k x 2) with the least free width across
    it, every ``step_m``, leaving out the first and last ``exempt_m`` and the sideways leg (from
    ``sideways_from_m`` along the route); None when nothing is left."""
    pts = np.asarray(points, dtype=float)
    seg = np.hypot(*np.diff(pts, axis=0).T)
    cumulative = np.concatenate([[0.0], np.cumsum(seg)])
    total = float(cumulative[-1])
    end = min(total - exempt_m, sideways_from_m)
    if end <= exempt_m:
        return None
    s = np.arange(exempt_m, end, step_m)
    leg = np.clip(np.searchsorted(cumulative, s, side="right") - 1, 0, len(pts) - 2)
    frac = (s - cumulative[leg]) / np.maximum(seg[leg], 1e-12)
    xy = pts[leg] + frac[:, None] * (pts[leg + 1] - pts[leg])
    d = pts[leg + 1] - pts[leg]
    headings = np.arctan2(d[:, 1], d[:, 0])
    across = side_distances(index, xy, headings, reach_m)
    widths = across.sum(axis=1)
    k = int(np.argmin(widths))
    return Passage((float(xy[k, 0]), float(xy[k, 1])), float(widths[k]), float(s[k]), float(headings[k]),
                   float(across[k, 0]), float(across[k, 1]))
