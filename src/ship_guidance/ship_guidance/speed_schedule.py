"""The speed schedule along a planned route: map speed zones plus an approach profile. No ROS.

The hard limit at a point of the route is the least of

* ``cruise_mps`` (open water),
* ``near_berth_mps`` within ``near_berth_ship_lengths`` ship lengths of the berth (along the route),
* ``final_mps`` in the last ``final_distance_m``,
* ``arrival_mps`` over the last ``arrival_distance_m`` (fender design practice: berthing below
  ~0.15 m/s; by default the docking distance, so the ship *arrives* - comes within docking
  distance - at berthing speed, not only at the berth point itself),
* the ``max_speed_mps`` of every map speed zone (a polygon) the route point lies in.

A ship cannot drop its speed at a step, so the schedule is that limit made reachable: going
backwards from the berth ``v(s) = min(limit(s), sqrt(v(s + ds)^2 + 2 a ds))`` with the braking
deceleration ``a`` (``deceleration_mps2``), on a grid of ``grid_m``.  Distances are along the
route polyline from the start (the first leg included).

Used twice: guidance publishes the limit ahead of the ship (``guidance/speed_limit``, contract
4: the least over ``preview_s`` of sailing at the limit) and places its lookahead reference so
that the ship following it keeps the schedule (:func:`ship_guidance.switcher.lookahead_reference`);
``time_needed_s`` is the sailing time at the schedule, from which the time limit follows.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import shapely

from ship_guidance.passages import clearance_speed_limits

SpeedZone = tuple[shapely.Geometry, float]  # (polygon, max_speed_mps), contract 4


@dataclass(frozen=True)
class SpeedScheduleSettings:
    """Defaults in config/ship_gnc.yaml (guidance, ``speed.*``); m/s, m, m/s^2, s."""

    cruise_mps: float = 2.5
    near_berth_mps: float = 0.9
    near_berth_ship_lengths: float = 3.0
    final_mps: float = 0.3
    final_distance_m: float = 50.0
    arrival_mps: float = 0.12
    arrival_distance_m: float = 5.0
    deceleration_mps2: float = 0.005
    sway_max_mps: float = 0.5
    preview_s: float = 60.0
    grid_m: float = 5.0
    narrow_width_beams: float = 3.0  # a passage narrower than this many beams (free width across the route) ...
    narrow_mps: float = 1.0  # ... is sailed at no more than this (ship_guidance.passages)
    clearance_beams_per_mps: float = 0.12  # at speed v the hull keeps this * beam * v to the nearer side


@dataclass(frozen=True)
class LateralLeg:
    """The alongside manoeuvre's last leg, sailed sideways (ship_guidance.berthing); m/s, m."""

    stop_mps: float = 0.1  # at the pre-berth point, and the surge limit on the leg
    lateral_mps: float = 0.15
    final_mps: float = 0.08
    final_distance_m: float = 10.0


class SpeedSchedule:
    """The schedule of one route (``points``: start, waypoints..., berth, k x 2, ENU m)."""

    def __init__(self, points: np.ndarray, settings: SpeedScheduleSettings, length_m: float,
                 zones: Sequence[SpeedZone] = (), lateral: LateralLeg | None = None,
                 sides: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None, beam_m: float = 0.0) -> None:
        """``sides(xy, headings)``: the distances (k x 2) to port and starboard from route points
        to the first obstacle across the route (:func:`ship_guidance.passages.side_distances`);
        where their sum, the free width, is under ``narrow_width_beams * beam_m`` the limit is
        ``narrow_mps``, and everywhere the speed keeps ``clearance_beams_per_mps * beam * v``
        between the hull and the nearer side."""
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or len(pts) < 2:
            raise ValueError("a route needs at least a start and a berth")
        self.settings = settings
        seg = np.hypot(*np.diff(pts, axis=0).T)
        self.points = pts
        self.cumulative_m = np.concatenate([[0.0], np.cumsum(seg)])
        self.total_m = float(self.cumulative_m[-1])
        n = max(int(math.ceil(self.total_m / settings.grid_m)), 1)
        self.s_grid = np.linspace(0.0, self.total_m, n + 1)
        to_go = self.total_m - self.s_grid
        limit = np.full(len(self.s_grid), settings.cruise_mps)
        limit = np.where(to_go <= settings.near_berth_ship_lengths * length_m,
                         np.minimum(limit, settings.near_berth_mps), limit)
        limit = np.where(to_go <= settings.final_distance_m, np.minimum(limit, settings.final_mps), limit)
        limit = np.where(to_go <= settings.arrival_distance_m, np.minimum(limit, settings.arrival_mps), limit)
        limit[-1] = min(limit[-1], settings.arrival_mps)
        self.lateral = lateral
        self.lateral_from_m = math.inf  # where the sideways leg starts (alongside), along the route
        if lateral is not None:
            side_m = float(seg[-1])
            self.lateral_from_m = self.total_m - side_m
            on_leg = to_go <= side_m + 1e-9
            limit = np.where(on_leg, np.minimum(limit, lateral.lateral_mps), limit)
            limit = np.where(to_go <= lateral.final_distance_m, np.minimum(limit, lateral.final_mps), limit)
            # stopped at the pre-berth point: the grid point at (or just past) it
            k = int(np.searchsorted(self.s_grid, self.lateral_from_m - 1e-9))
            limit[min(k, len(limit) - 1)] = min(limit[min(k, len(limit) - 1)], lateral.stop_mps)
            if k > 0 and self.s_grid[k] - self.lateral_from_m > 1e-6:
                limit[k - 1] = min(limit[k - 1], lateral.stop_mps)
        xy = self.position(self.s_grid)
        for polygon, max_speed in zones:
            inside = shapely.contains_xy(polygon, xy[:, 0], xy[:, 1]) | shapely.intersects_xy(polygon, xy[:, 0],
                                                                                            xy[:, 1])
            limit = np.where(inside, np.minimum(limit, float(max_speed)), limit)
        self.narrow_m = 0.0  # length of the route in narrows
        self.clearance_limited_m = 0.0  # length of the route where the speed-dependent clearance sets the limit
        if sides is not None and beam_m > 0.0:
            leg = np.clip(np.searchsorted(self.cumulative_m, self.s_grid, side="right") - 1, 0, len(pts) - 2)
            d = pts[leg + 1] - pts[leg]
            across = sides(xy, np.arctan2(d[:, 1], d[:, 0]))
            width = across.sum(axis=1)
            narrow = width < settings.narrow_width_beams * beam_m
            clearance_limit = clearance_speed_limits(across, beam_m, settings.clearance_beams_per_mps)
            if lateral is not None:  # the lateral leg lies beside the quay by design: its own limits
                beside = self.s_grid >= self.lateral_from_m
                narrow &= ~beside
                clearance_limit[beside] = math.inf
            limit = np.where(narrow, np.minimum(limit, settings.narrow_mps), limit)
            limit = np.minimum(limit, clearance_limit)
            self.narrow_m = float(narrow.sum() * settings.grid_m)
            self.clearance_limited_m = float((clearance_limit < limit + 1e-12).sum() * settings.grid_m)
        self.hard_limit = limit
        v = limit.copy()
        ds = np.diff(self.s_grid)
        a = settings.deceleration_mps2
        for i in range(len(v) - 2, -1, -1):
            v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2.0 * a * ds[i]))
        self.limit = v
        # the per-step lookups' constants as Python numbers (a numpy call per scalar costs more)
        self._legs = [self._leg(i) for i in range(len(pts) - 1)]
        self._grid, self._limits = self.s_grid.tolist(), self.limit.tolist()

    def _leg(self, leg: int) -> tuple[float, float, float, float, float, float]:
        """Leg ``leg``'s start, direction, length (``np.hypot``) and distance along the route."""
        a, b = self.points[leg], self.points[leg + 1]
        d = b - a
        return (float(a[0]), float(a[1]), float(d[0]), float(d[1]), float(np.hypot(*d)),
                float(self.cumulative_m[leg]))

    def position(self, s_m: np.ndarray) -> np.ndarray:
        """Points at distances ``s_m`` along the route."""
        s_m = np.clip(np.atleast_1d(s_m), 0.0, self.total_m)
        x = np.interp(s_m, self.cumulative_m, self.points[:, 0])
        y = np.interp(s_m, self.cumulative_m, self.points[:, 1])
        return np.stack([x, y], axis=-1)

    def along(self, x: float, y: float, leg: int) -> float:
        """Distance along the route of the ship's projection on leg ``leg`` (points[leg] -> points[leg+1])."""
        leg = min(max(int(leg), 0), len(self.points) - 2)
        a0, a1, d0, d1, length, start = self._legs[leg]
        if length < 1e-9:
            return start
        # Python floats: a huge pose overflows to inf quietly, and is then at one end of the leg
        t = ((float(x) - a0) * d0 + (float(y) - a1) * d1) / length
        t = 0.0 if math.isnan(t) else min(max(t, 0.0), length)  # NaN (inf - inf): the leg start
        return start + t

    def limit_at(self, s_m: float) -> float:
        """The schedule (m/s) at distance ``s_m``: the lower of the two grid values around it."""
        i = bisect_right(self._grid, min(max(s_m, 0.0), self.total_m))  # np.searchsorted(side="right")
        lo, hi = max(i - 1, 0), min(i, len(self._limits) - 1)
        return min(self._limits[lo], self._limits[hi])

    def preview_limit(self, s_m: float) -> float:
        """The least schedule over the stretch the ship covers in ``preview_s`` at the limit (contract 4)."""
        reach = s_m + self.limit_at(s_m) * self.settings.preview_s
        lo = bisect_right(self._grid, s_m) - 1
        hi = bisect_right(self._grid, reach)
        window = self._limits[max(lo, 0):max(hi, lo + 1) + 1]
        return float(min(min(window), self.limit_at(s_m)))

    def limits(self, s_m: float) -> tuple[float, float]:
        """(|surge|, |sway|) limits at distance ``s_m`` (contract 4): on a sideways leg the
        schedule's value bounds the sway and the surge is held to the stop speed; elsewhere the
        schedule bounds the surge and the sway cap (never above it) the sway."""
        along = self.preview_limit(s_m)
        if self.lateral is not None and s_m >= self.lateral_from_m - 1e-6:
            return float(min(self.lateral.stop_mps, along)), float(along)
        return along, self.sway_limit(along)

    def along_limit(self, s_m: float) -> float:
        """The limit on the speed along the route at ``s_m`` (the sway on a sideways leg)."""
        return self.preview_limit(s_m)

    def sway_limit(self, surge_limit_mps: float) -> float:
        """Largest allowed |sway| (m/s): the sway cap, never above the surge limit."""
        return float(min(self.settings.sway_max_mps, surge_limit_mps))

    def time_needed_s(self) -> float:
        """Sailing time (s) from start to berth at the schedule (trapezoidal over the grid)."""
        v = np.maximum(self.limit, 1e-3)
        ds = np.diff(self.s_grid)
        return float(np.sum(ds * 0.5 * (1.0 / v[:-1] + 1.0 / v[1:])))
