"""A witness that no route exists, found without the planner: for judging refusals. No ROS.

The hull's centre stays at least half a beam + the berth margin from land and quays on every
route the planner's rules allow (every margin it has is at least the berth margin, and the
hull is a beam wide at its centre).  So a route needs start and berth in one connected piece
of the water at least that far from every obstacle.  When the start or the berth lies closer
than that, or the piece that holds the start does not hold the berth, no route exists.  The
witness is one-sided: its absence does not show that a route exists.
"""

from __future__ import annotations

import shapely

from ship_guidance.harbour_map import HarbourMap


def no_route_witness(harbour: HarbourMap, start: tuple[float, ...], berth: tuple[float, ...], beam_m: float,
                     berth_margin_m: float, padding_m: float = 1000.0) -> str:
    """Why no route can exist from ``start`` to ``berth`` (x, y, ...; ENU m), or '' when this
    test finds no reason (the water ``padding_m`` beyond the obstacles and both points counts)."""
    need = 0.5 * beam_m + berth_margin_m
    parts = [g for g in (harbour.land, *harbour.quays) if not g.is_empty]
    if not parts:
        return ""
    blocked = shapely.union_all([g.buffer(need) for g in parts])
    for name, pose in (("start", start), ("berth", berth)):
        if blocked.contains(shapely.Point(pose[:2])):
            return f"the {name} lies within {need:.0f} m (half beam + berth margin) of land or a quay"
    x0, y0, x1, y1 = shapely.MultiPoint([start[:2], berth[:2]]).union(blocked).bounds
    water = shapely.box(x0 - padding_m, y0 - padding_m, x1 + padding_m, y1 + padding_m).difference(blocked)
    for piece in shapely.get_parts(water):
        if piece.contains(shapely.Point(start[:2])):
            if piece.contains(shapely.Point(berth[:2])):
                return ""
            return f"the water {need:.0f} m clear of every obstacle does not connect start and berth"
    return ""
