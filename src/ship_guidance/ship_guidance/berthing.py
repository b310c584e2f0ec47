"""Berthing manoeuvres: how the route ends at the berth (alongside a quay, or along the berth line). No ROS.

Two manoeuvres end a route:

* **line** (the planner's own, :func:`ship_guidance.voronoi_planner.plan_route`): the ship
  joins the berth line ``approach_distance_m`` astern of the berth (ahead of it for a
  stern-first ``approach: astern``) and sails along it into the berth.  This is how a ship
  enters a basin end, a finger-pier slip or a stern-to ramp, and a jetty whose line runs out
  into open water.
* **alongside**, as pilots berth a large ship at a quay wall or a river bank: the ship sails
  parallel to the quay on the berth heading, ``stand-off`` out from the berth, to the
  **pre-berth point** abeam of the berth, stops there, and closes the stand-off sideways with
  its heading held (port or starboard side to: the side that faces the quay).  The route up
  to the pre-berth point is planned by ``plan_route`` to the pre-berth pose (so its approach
  leg runs parallel to the quay, the hull sweeps of every leg and turn checked as before);
  the lateral leg is the hull moved sideways from the pre-berth pose to the berth, checked
  with the berth margin: the wall comes as close as the berth itself puts it and nothing
  closer, whatever else lies beside the lateral path (a moored ship ahead or astern).

``manoeuvre: auto`` (default) plans alongside when a quay or bank lies abeam of the berth
(within ``quay_detect_beams`` beams of either side of the hull, nearer on one side) and the
pre-berth pose has free water; else, or when alongside does not plan, along the line.
A stern-first berth always uses the line.  The speed schedule
(:mod:`ship_guidance.speed_schedule`) slows the ship to ``stop_mps`` at the pre-berth point
and holds the lateral speed to ``lateral_mps`` (``lateral_final_mps`` over the last
``lateral_final_distance_m``), with the surge held to ``stop_mps``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import Polygon

from ship_gnc_model.hull import hull_at, leg_sweeps
from ship_guidance.harbour_map import HarbourMap
from ship_guidance.hull_sweep import ObstacleIndex, describe
from ship_guidance.voronoi_planner import PlannerSettings, PlanningError, Route, Waypoint, plan_route

MANOEUVRES = ("auto", "line", "alongside")
SIDES = ("port", "starboard", "either")


@dataclass(frozen=True)
class BerthingSettings:
    """The alongside manoeuvre's tunables (``berthing.*`` in config/ship_gnc.yaml); m, m/s, beams."""

    manoeuvre: str = "auto"
    standoff_beams: float = 1.5  # pre-berth point: this many beams abeam of the berth, away from the quay
    quay_detect_beams: float = 1.0  # a quay within this many beams of a hull side makes the berth alongside
    lateral_mps: float = 0.15  # largest sideways speed while closing the quay
    lateral_final_mps: float = 0.08  # ... over the last lateral_final_distance_m
    lateral_final_distance_m: float = 10.0
    stop_mps: float = 0.1  # speed at the pre-berth point, and the largest surge on the lateral leg


@dataclass(frozen=True)
class QuaySide:
    """Which side of a berthed hull faces a quay, and how far each side's nearest obstacle is (m)."""

    side: str | None  # port | starboard | None (no obstacle abeam within the reach)
    port_m: float
    starboard_m: float


def _side_strip(length_m: float, beam_m: float, x: float, y: float, yaw: float, sign: float,
                reach_m: float) -> Polygon:
    """The water abeam of one side of the hull (sign +1 port, -1 starboard), ``reach_m`` wide."""
    half_l, half_b = 0.5 * length_m, 0.5 * beam_m
    body = np.array([(-half_l, sign * half_b), (half_l, sign * half_b),
                     (half_l, sign * (half_b + reach_m)), (-half_l, sign * (half_b + reach_m))])
    c, s = math.cos(yaw), math.sin(yaw)
    world = body @ np.array([[c, s], [-s, c]]) + np.array([x, y])
    return Polygon(world)


def quay_side(index: ObstacleIndex, length_m: float, beam_m: float, berth: tuple[float, float, float],
              reach_m: float) -> QuaySide:
    """The side of the hull at ``berth`` that faces the nearest obstacle abeam (within ``reach_m``
    of the hull's side), from the obstacles lying in the strip beside each side."""
    x, y, yaw = berth
    hull_side = {}
    for name, sign in (("port", 1.0), ("starboard", -1.0)):
        strip = _side_strip(length_m, beam_m, x, y, yaw, sign, reach_m)
        edge = shapely.LineString(list(strip.exterior.coords)[:2])  # the hull's side
        hits = index.tree.query(strip, predicate="intersects") if index.tree is not None else []
        d = math.inf
        for j in np.atleast_1d(hits):
            part = shapely.intersection(index.parts[int(j)], strip)
            if not part.is_empty:
                d = min(d, float(part.distance(edge)))
        hull_side[name] = d
    port, stbd = hull_side["port"], hull_side["starboard"]
    side = None if not (math.isfinite(port) or math.isfinite(stbd)) else ("port" if port <= stbd else "starboard")
    return QuaySide(side, port, stbd)


def heading_for_side(index: ObstacleIndex, length_m: float, beam_m: float, berth: tuple[float, float, float],
                     side: str, reach_m: float) -> float | None:
    """The berth heading (the given one or its reverse) that puts ``side`` to the quay, or None
    when no quay lies abeam."""
    found = quay_side(index, length_m, beam_m, berth, reach_m)
    if found.side is None:
        return None
    return berth[2] if found.side == side else math.remainder(berth[2] + math.pi, 2.0 * math.pi)


def heading_into_current(berth_yaw: float, current_toward_enu_rad: float) -> float:
    """The berth heading or its reverse, whichever points into a current setting toward the given direction."""
    if math.cos(berth_yaw - current_toward_enu_rad) > 0.0:  # the current would come from astern
        return math.remainder(berth_yaw + math.pi, 2.0 * math.pi)
    return berth_yaw


def standoff_m(settings: PlannerSettings, b: BerthingSettings) -> float:
    """The pre-berth point's lateral distance from the berth (m)."""
    return b.standoff_beams * settings.beam_m


def plan_alongside(harbour: HarbourMap, start: tuple[float, float, float], berth: tuple[float, float, float],
                   settings: PlannerSettings, b: BerthingSettings, index: ObstacleIndex | None = None,
                   found: QuaySide | None = None) -> Route:
    """The alongside manoeuvre: the route to the pre-berth pose, then the lateral leg to the berth."""
    index = index or ObstacleIndex(harbour)
    hull = settings.hull
    found = found or quay_side(index, hull.length_m, settings.beam_m, berth, b.quay_detect_beams * settings.beam_m)
    if found.side is None:
        raise PlanningError(f"alongside: no quay or bank lies abeam of the berth {describe(berth[:2])} within "
                            f"{b.quay_detect_beams:g} beams (berthing.quay_detect_beams) of either side")
    x, y, yaw = berth
    port = np.array([-math.sin(yaw), math.cos(yaw)])
    away = -port if found.side == "port" else port
    pre_xy = np.array([x, y]) + standoff_m(settings, b) * away
    if harbour.is_on_land(float(pre_xy[0]), float(pre_xy[1])):
        raise PlanningError(f"alongside: the pre-berth point {describe(pre_xy)} ({standoff_m(settings, b):.0f} m "
                            f"abeam of the berth, {found.side} side to) is on land: lower berthing.standoff_beams")
    lateral = leg_sweeps(hull, pre_xy, np.array([x, y]), np.array([yaw]))[0]
    lateral_clear = float(index.distances(np.array([lateral]))[0])
    if lateral_clear < settings.berth_margin_m - 1e-9:
        near = index.nearest(lateral)
        raise PlanningError(f"alongside: the lateral leg from the pre-berth point {describe(pre_xy)} to the berth "
                            f"{describe((x, y))} leaves the hull {lateral_clear:.1f} m from the obstacle at "
                            f"{describe(near.obstacle_xy)}; it needs {settings.berth_margin_m:.1f} m (berth_margin_m): "
                            "lower berthing.standoff_beams or move the berth")
    pre_hull = hull_at(hull, float(pre_xy[0]), float(pre_xy[1]), yaw)
    if float(index.distances(np.array([pre_hull]))[0]) < settings.berth_margin_m:
        raise PlanningError(f"alongside: the hull at the pre-berth point {describe(pre_xy)} is closer than "
                            f"berth_margin_m {settings.berth_margin_m:g} m to an obstacle: lower "
                            "berthing.standoff_beams")
    inner = dataclasses.replace(settings, approach="ahead")
    try:
        route = plan_route(harbour, start, (float(pre_xy[0]), float(pre_xy[1]), yaw), inner)
    except PlanningError as exc:
        raise PlanningError(f"alongside ({found.side} side to, pre-berth point {describe(pre_xy)}): {exc}") from None
    last = route.waypoints[-1]
    waypoints = [*route.waypoints[:-1], dataclasses.replace(last, kind="pre_berth"),
                 Waypoint(float(x), float(y), float(yaw), "berth", leg_yaw_rad=float(yaw))]
    return dataclasses.replace(route, waypoints=waypoints,
                               approach_hull_clearance_m=min(route.approach_hull_clearance_m, lateral_clear),
                               manoeuvre="alongside", berth_side=found.side, lateral_clearance_m=lateral_clear)


def plan_berthing(harbour: HarbourMap, start: tuple[float, float, float], berth: tuple[float, float, float],
                  settings: PlannerSettings, b: BerthingSettings, manoeuvre: str | None = None) -> Route:
    """Plan the route and its berthing manoeuvre (``manoeuvre``: the berth's own, else ``b.manoeuvre``)."""
    how = manoeuvre or b.manoeuvre
    if how not in MANOEUVRES:
        raise PlanningError(f"berthing manoeuvre must be one of {MANOEUVRES}, not {how!r}")
    if how == "line" or (how == "auto" and settings.approach == "astern"):
        return plan_route(harbour, start, berth, settings)
    index = ObstacleIndex(harbour)
    hull = settings.hull
    found = quay_side(index, hull.length_m, settings.beam_m, berth, b.quay_detect_beams * settings.beam_m)
    if how == "alongside":
        return plan_alongside(harbour, start, berth, settings, b, index, found)
    # auto: alongside where a quay lies abeam, along the line otherwise or when alongside does not plan
    alongside_error: PlanningError | None = None
    if found.side is not None:
        try:
            return plan_alongside(harbour, start, berth, settings, b, index, found)
        except PlanningError as exc:
            alongside_error = exc
    try:
        return plan_route(harbour, start, berth, settings)
    except PlanningError as exc:
        if alongside_error is None:
            raise
        raise PlanningError(f"{exc}; and {alongside_error}") from None
