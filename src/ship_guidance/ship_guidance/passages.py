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
"""

from __future__ import annotations

import numpy as np
import shapely

from ship_guidance.hull_sweep import ObstacleIndex


def free_widths(index: ObstacleIndex, xy: np.ndarray, headings: np.ndarray, reach_m: float) -> np.ndarray:
    """Free width (m) across the route at each point ``xy`` (k x 2), the route heading ``headings`` (k).

    Points on land get width 0.
    """
    xy = np.atleast_2d(np.asarray(xy, dtype=float))
    k = len(xy)
    if index.tree is None or not k:
        return np.full(k, 2.0 * reach_m)
    normal = np.stack([-np.sin(headings), np.cos(headings)], axis=1)
    widths = np.zeros(k)
    for sign in (1.0, -1.0):
        ends = xy + sign * reach_m * normal
        rays = shapely.linestrings(np.stack([xy, ends], axis=1))
        ray_idx, part_idx = index.tree.query(rays, predicate="intersects")
        side = np.full(k, reach_m)
        if len(ray_idx):
            hits = shapely.intersection(rays[ray_idx], index.parts[part_idx])
            d = shapely.distance(shapely.points(xy[ray_idx]), hits)
            np.minimum.at(side, ray_idx, np.where(np.isfinite(d), d, reach_m))
        widths += side
    if index.land is not None:
        widths[shapely.contains_xy(index.land, xy[:, 0], xy[:, 1])] = 0.0
    return widths
