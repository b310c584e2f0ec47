"""The intended motion over the MPC's horizon: poses at ``t_k + j Ts`` along the route. No ROS.

The thesis hands the MPC one lookahead point per step, so every plan brakes to a stop at that
point while the ship sails on.  Here guidance hands it the whole horizon instead
(``guidance/reference_path``, docs/interfaces.md): from the ship's projection on the active
leg, the route is sailed at the speed schedule (:mod:`ship_guidance.speed_schedule`, the same
limit the ``guidance/speed_limit`` rows enforce), reached from the ship's present speed at no
more than ``acceleration_mps2`` (a plan the ship can fly from where it is), through the
approach and the final berthing phase; once at the berth the pose is held there.

Headings: on each leg the leg's held heading (the approach leg: the berth's, also stern
first), else the leg's direction; at the berth the berth heading.  The speeds are implicit in
the poses (``(p_{j+1} - p_j) / Ts``).  All in the map frame (ENU), yaw in radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ship_guidance.speed_schedule import SpeedSchedule
from ship_guidance.voronoi_planner import Waypoint

GRID_POINTS = 200  # intervals of the distance grid over the horizon's reach


@dataclass(frozen=True)
class TrajectorySettings:
    """Defaults in config/ship_gnc.yaml (guidance, ``trajectory.*``)."""

    step_s: float = 10.0  # spacing of the poses (the MPC's Ts)
    horizon_s: float = 200.0  # time covered after t_k (at least the MPC's N Ts)
    acceleration_mps2: float = 0.01  # largest gain of speed along the route (estimate, see config)


class ReferenceTrajectory:
    """Poses along one route at the schedule (``schedule.points``: start, waypoints..., berth)."""

    def __init__(self, schedule: SpeedSchedule, waypoints: list[Waypoint], settings: TrajectorySettings) -> None:
        pts = schedule.points
        if len(pts) != len(waypoints) + 1:
            raise ValueError("the schedule's points must be the start followed by the waypoints")
        if not (settings.step_s > 0.0 and settings.horizon_s >= settings.step_s and settings.acceleration_mps2 > 0.0):
            raise ValueError("trajectory step_s and acceleration_mps2 must be > 0 and horizon_s >= step_s")
        self.schedule = schedule
        self.settings = settings
        self.steps = int(math.ceil(settings.horizon_s / settings.step_s - 1e-9))
        self._cumulative = schedule.cumulative_m.tolist()
        self._yaw = []
        for i, wp in enumerate(waypoints):
            d = pts[i + 1] - pts[i]
            self._yaw.append(wp.leg_yaw_rad if wp.leg_yaw_rad is not None else math.atan2(float(d[1]), float(d[0])))
        self._berth_yaw = float(waypoints[-1].yaw_rad)
        self._grid = schedule.s_grid
        self._top_mps = float(np.max(schedule.limit))
        self._unit = (np.arange(GRID_POINTS + 1) / GRID_POINTS) ** 2  # dense near the ship

    def distances(self, s0_m: float, speed0_mps: float) -> np.ndarray:
        """Distances along the route (steps + 1,) at ``t_k + j step_s``, from ``s0_m`` at ``speed0_mps``.

        The speed along the route is ``v(s) = min(schedule(s), sqrt(v0^2 + 2 a (s - s0)))``: the
        schedule (reachable braking by construction) capped by speeding up at ``a`` from the
        ship's speed, both as speeds over distance; time is ``int ds / v`` on a grid dense near
        ``s0`` (where ``v`` may start at zero), midpoint speeds per interval."""
        st, sch = self.settings, self.schedule
        s0 = min(max(float(s0_m), 0.0), sch.total_m)
        v0 = max(float(speed0_mps), 0.0)
        horizon = self.steps * st.step_s
        reach = min(sch.total_m - s0, max(self._top_mps, v0) * horizon)
        t_grid = st.step_s * np.arange(self.steps + 1)
        if reach <= 1e-9:
            return np.full(self.steps + 1, s0)
        s = s0 + reach * self._unit
        mid = 0.5 * (s[:-1] + s[1:])
        i = np.clip(np.searchsorted(self._grid, mid, side="right"), 1, len(self._grid) - 1)
        sched = np.minimum(sch.limit[i - 1], sch.limit[i])  # limit_at's value, for every midpoint
        v = np.maximum(np.minimum(sched, np.sqrt(v0 * v0 + 2.0 * st.acceleration_mps2 * (mid - s0))), 1e-6)
        t = np.concatenate([[0.0], np.cumsum(np.diff(s) / v)])
        return np.interp(t_grid, t, s)  # past the grid's end (the berth, or beyond the reach): held

    def poses(self, s0_m: float, leg: int, speed0_mps: float) -> np.ndarray:
        """(steps + 1, 3) ``[x, y, yaw]`` (ENU) at ``t_k + j step_s``; ``leg`` the active leg
        (its waypoint index): the headings of the legs already left are never used again."""
        s = self.distances(s0_m, speed0_mps)
        xy = self.schedule.position(s)
        total = self.schedule.total_m
        yaw = np.empty(len(s))
        first = min(max(int(leg), 0), len(self._yaw) - 1)
        for j, sj in enumerate(s.tolist()):
            if sj >= total - 1e-9:
                yaw[j] = self._berth_yaw
                continue
            i = first
            while i < len(self._yaw) - 1 and sj >= self._cumulative[i + 1]:
                i += 1
            yaw[j] = self._yaw[i]
        return np.column_stack([xy, np.unwrap(yaw)])
