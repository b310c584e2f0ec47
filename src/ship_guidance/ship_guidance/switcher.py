"""Waypoint switching on the convex-area test (thesis 4.3) and the docked state. No ROS.

The active waypoint ``i`` counts as reached when the ship is inside its area::

    sqrt((x - x_i)^2 + (y - y_i)^2) < tol1_i   and   |psi - psi_i| < tol2_i

*and* is nearer to waypoint ``i`` than to the previous one.  The second condition is the
guard against the thesis's warning (chapter 5): with a large tolerance the next waypoint's
area can already contain the ship at the moment it switches, and without the guard it
would be taken as reached at once and skipped.  At most one switch happens per update.

**Or already on the next leg**: past waypoint ``i`` along the next leg, within ``tol1_i`` of
that leg's line and within ``tol2_i`` of the heading (and nearer to ``i`` than to the
previous one).  A ship that came to rest lined up on the next leg a little beyond the area
was never switched: its projection on the active leg stays clamped at the leg's end, the
reference path restarted from there at rest every step, and the ship sat 5.6 m past the
entry point of a generated basin until the time limit (harbour seed 712; 3 of 40 basin-end
cases, bench/generated_harbours.py --first 700).

Docked (thesis 1.3): within ``position_m`` and ``heading_rad`` of the berth with speed
below ``speed_mps`` for ``hold_s`` seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ship_gnc_common.frames import wrap_angle
from ship_guidance.voronoi_planner import Waypoint


@dataclass(frozen=True)
class DockingCriterion:
    """Thesis 1.3: 5 m and 5 deg, plus speed and hold time."""

    position_m: float
    heading_rad: float
    speed_mps: float
    hold_s: float


@dataclass(frozen=True)
class SwitcherStatus:
    """What the switcher knows after an update."""

    active_index: int
    switched: bool
    distance_to_go_m: float  # to the active waypoint, then along the remaining route
    docked: bool
    within_berth_tolerance: bool


def tolerance_schedule(values: list[float], count: int) -> list[float]:
    """Spread a preset (thesis appendix A: first waypoint first, shrinking) over ``count``.

    The preset's values are interpolated linearly from the first to the last waypoint.
    """
    if count <= 0:
        return []
    if len(values) == 1 or count == 1:
        return [float(values[0])] * count
    grid = np.linspace(0.0, 1.0, len(values))
    return [float(v) for v in np.interp(np.linspace(0.0, 1.0, count), grid, values)]


class WaypointSwitcher:
    """Keeps the active waypoint; :meth:`update` once per step with the ship's pose."""

    def __init__(self, waypoints: list[Waypoint], start_xy: tuple[float, float], position_tol_m: list[float],
                 yaw_tol_rad: list[float], docking: DockingCriterion) -> None:
        if not waypoints or waypoints[-1].kind != "berth":
            raise ValueError("the last waypoint must be the berth")
        n = len(waypoints) - 1  # the berth uses the docking criterion
        if len(position_tol_m) != n or len(yaw_tol_rad) != n:
            raise ValueError(f"need {n} position and yaw tolerances, one per waypoint before the berth")
        self.waypoints = waypoints
        self.position_tol = [*position_tol_m, docking.position_m]
        self.yaw_tol = [*yaw_tol_rad, docking.heading_rad]
        self.docking = docking
        self.active = 0
        self.switches = 0
        self._previous_xy = start_xy
        self._inside_since_s: float | None = None
        self.docked = False

    @property
    def active_waypoint(self) -> Waypoint:
        """The waypoint being approached now."""
        return self.waypoints[self.active]

    @property
    def previous_xy(self) -> tuple[float, float]:
        """Where the current leg starts: the last waypoint reached (or the start)."""
        return self._previous_xy

    def update(self, time_s: float, x: float, y: float, yaw: float, speed_mps: float) -> SwitcherStatus:
        """:meth:`advance` then :meth:`check_docked` for one pose and speed."""
        switched = self.advance(x, y, yaw)
        within = self.check_docked(time_s, x, y, yaw, speed_mps)
        return SwitcherStatus(self.active, switched, self.distance_to_go(x, y), self.docked, within)

    def advance(self, x: float, y: float, yaw: float) -> bool:
        """Switch to the next waypoint if the active one is reached (at most one per call)."""
        wp = self.active_waypoint
        if self.active < len(self.waypoints) - 1 and self._reached(wp, x, y, yaw):
            self._previous_xy = (wp.x_m, wp.y_m)
            self.active += 1
            self.switches += 1
            return True
        return False

    def check_docked(self, time_s: float, x: float, y: float, yaw: float, speed_mps: float) -> bool:
        """Update the docked state; returns whether the pose is within the berth tolerance."""
        berth = self.waypoints[-1]
        within = (self.active == len(self.waypoints) - 1
                  and math.hypot(x - berth.x_m, y - berth.y_m) < self.docking.position_m
                  and abs(wrap_angle(yaw - berth.yaw_rad)) < self.docking.heading_rad)
        if within and speed_mps < self.docking.speed_mps:
            if self._inside_since_s is None:
                self._inside_since_s = time_s
            if time_s - self._inside_since_s >= self.docking.hold_s:
                self.docked = True
        else:
            self._inside_since_s = None
        return within

    def _reached(self, wp: Waypoint, x: float, y: float, yaw: float) -> bool:
        i = self.active
        distance = math.hypot(x - wp.x_m, y - wp.y_m)
        if abs(wrap_angle(yaw - wp.yaw_rad)) >= self.yaw_tol[i]:
            return False
        if distance >= math.hypot(x - self._previous_xy[0], y - self._previous_xy[1]):
            return False
        return distance < self.position_tol[i] or self._on_next_leg(i, x, y)

    def _on_next_leg(self, i: int, x: float, y: float) -> bool:
        """Whether the ship is past waypoint ``i`` along the next leg and within ``tol1_i`` of its line."""
        if i + 1 >= len(self.waypoints):
            return False
        a, b = self.waypoints[i], self.waypoints[i + 1]
        dx, dy = b.x_m - a.x_m, b.y_m - a.y_m
        length = math.hypot(dx, dy)
        if length < 1e-9:
            return False
        along = ((x - a.x_m) * dx + (y - a.y_m) * dy) / length
        across = abs((x - a.x_m) * dy - (y - a.y_m) * dx) / length
        return 0.0 <= along <= length and across < self.position_tol[i]

    def distance_to_go(self, x: float, y: float) -> float:
        """Metres to the active waypoint and then along the remaining waypoints."""
        wp = self.active_waypoint
        total = math.hypot(x - wp.x_m, y - wp.y_m)
        for a, b in zip(self.waypoints[self.active:], self.waypoints[self.active + 1:]):
            total += math.hypot(b.x_m - a.x_m, b.y_m - a.y_m)
        return total


def lookahead_reference(previous_xy: tuple[float, float], waypoint: Waypoint, x: float, y: float,
                        lookahead_m: float, speed_limit_mps: float | None = None,
                        lead_s: float = 0.0) -> tuple[float, float, float]:
    """A carrot ahead of the ship's projection on the leg to ``waypoint``.

    The carrot is ``lookahead_m`` ahead, or, with a speed limit, ``min(lookahead_m,
    speed_limit_mps * lead_s)``: the MPC closes a position error ``e`` at about ``e / lead_s``
    (``reference_lead_s``: measured, 80 m ahead gave the ferry 2.4 m/s, 33 s), so the ship
    following the carrot keeps the schedule; the MPC's own speed rows (contract 4) bound it
    exactly.  Yaw along the leg, or the leg's held heading (the approach leg: the berth's,
    also stern first); once the waypoint is within the carrot distance, the waypoint itself
    with its own yaw.  Tracking the carrot keeps the ship on the planned (clear) leg instead
    of cutting across, which a pure point-to-point reference does on long legs.
    """
    ax, ay = previous_xy
    dx, dy = waypoint.x_m - ax, waypoint.y_m - ay
    length = math.hypot(dx, dy)
    ahead = lookahead_m
    if speed_limit_mps is not None and lead_s > 0.0:
        ahead = min(lookahead_m, max(speed_limit_mps, 0.0) * lead_s)
    if length < 1e-9 or ahead <= 0.0:
        return waypoint.x_m, waypoint.y_m, waypoint.yaw_rad
    along = ((x - ax) * dx + (y - ay) * dy) / length
    carrot = max(along, 0.0) + ahead
    if carrot >= length:
        return waypoint.x_m, waypoint.y_m, waypoint.yaw_rad
    yaw = waypoint.leg_yaw_rad if waypoint.leg_yaw_rad is not None else math.atan2(dy, dx)
    return ax + dx * carrot / length, ay + dy * carrot / length, yaw
