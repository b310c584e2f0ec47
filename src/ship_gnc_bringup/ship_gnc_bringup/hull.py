"""The ship's outline in the map frame, for clearance and collision checks (ENU, m)."""

from __future__ import annotations

import math

from shapely.geometry import Polygon


def hull_outline(x: float, y: float, yaw: float, length_m: float, beam_m: float) -> Polygon:
    """A pentagon hull: a rectangle aft, tapering to a point at the bow over one beam."""
    half_l, half_b = 0.5 * length_m, 0.5 * beam_m
    body = [(-half_l, -half_b), (half_l - beam_m, -half_b), (half_l, 0.0), (half_l - beam_m, half_b),
            (-half_l, half_b)]
    c, s = math.cos(yaw), math.sin(yaw)
    return Polygon([(x + c * px - s * py, y + s * px + c * py) for px, py in body])
