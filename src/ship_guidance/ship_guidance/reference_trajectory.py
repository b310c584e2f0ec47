"""The intended motion over the MPC's horizon: poses at ``t_k + j Ts`` along the route. No ROS.

The thesis hands the MPC one lookahead point per step, so every plan brakes to a stop at that
point while the ship sails on.  Here guidance hands it the whole horizon instead
(``guidance/reference_path``, docs/interfaces.md): from the ship's projection on the active
leg, the route is sailed at the speed schedule (:mod:`ship_guidance.speed_schedule`, the same
limit the ``guidance/speed_limit`` rows enforce, and never faster than the step's own limit,
which those rows hold over the whole horizon), reached from the ship's present speed at no
more than ``acceleration_mps2`` (a plan the ship can fly from where it is), through the
approach and the final berthing phase; once at the berth the pose is held there.  A ship
starting far off its first leg turns onto it in place first (the route check rotates the hull
about the start).

Headings: on each leg the leg's held heading (the approach leg: the berth's, also stern
first), else the leg's direction; at the berth the berth heading.  The speeds are implicit in
the poses (``(p_{j+1} - p_j) / Ts``).  All in the map frame (ENU), yaw in radians.

**Turns in place.** A waypoint where the heading changes by more than ``turn_in_place_deg``
(the approach point: the route's direction to the berth heading, up to 180 degrees) is
reached at rest - the speed braked to zero there at ``acceleration_mps2`` - and the heading
then turns at ``turn_rate_degps`` before the next leg starts from rest; a ship already at
that waypoint (its projection at the leg's end) turns on from its own heading.  The turn waits
for the ship: once begun (``turn_begun``, kept by guidance until the leg is left) the waypoint is
held and the turn goes on from the ship's heading even where a current has set the ship back
behind the waypoint (before, the heading reference then snapped back to the leg's and the
turn restarted: South Harbour under 0.5 m/s spun at the approach point until the time limit,
docs/mpc.md).  Without this
the path went round the corner at speed with the heading stepping by up to 126 degrees in one
pose, which no ship flies: the MPC's plans then swung from step to step (South Harbour: the
plan 20 m from the flown track 50 s ahead at the approach point, docs/mpc.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ship_guidance.speed_schedule import SpeedSchedule
from ship_guidance.voronoi_planner import Waypoint

GRID_POINTS = 200  # intervals of the distance grid over the horizon's reach
TURN_GRID_M = 200.0  # the grid is dense this far either side of a turn in place


@dataclass(frozen=True)
class TrajectorySettings:
    """Defaults in config/ship_gnc.yaml (guidance, ``trajectory.*``)."""

    step_s: float = 10.0  # spacing of the poses (the MPC's Ts)
    horizon_s: float = 200.0  # time covered after t_k (at least the MPC's N Ts)
    acceleration_mps2: float = 0.01  # largest gain of speed along the route (estimate, see config)
    turn_in_place_deg: float = 45.0  # a waypoint turning the heading more than this is a stop and turn
    turn_rate_degps: float = 0.75  # the turn in place's yaw rate (estimate, see config)


class ReferenceTrajectory:
    """Poses along one route at the schedule (``schedule.points``: start, waypoints..., berth)."""

    def __init__(self, schedule: SpeedSchedule, waypoints: list[Waypoint], settings: TrajectorySettings) -> None:
        pts = schedule.points
        if len(pts) != len(waypoints) + 1:
            raise ValueError("the schedule's points must be the start followed by the waypoints")
        if not (settings.step_s > 0.0 and settings.horizon_s >= settings.step_s and settings.acceleration_mps2 > 0.0
                and settings.turn_rate_degps > 0.0 and settings.turn_in_place_deg >= 0.0):
            raise ValueError("trajectory step_s, acceleration_mps2 and turn_rate_degps must be > 0, "
                             "turn_in_place_deg >= 0 and horizon_s >= step_s")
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
        # stop-and-turn waypoints: (index of the leg ending there, distance, yaw change)
        limit = math.radians(settings.turn_in_place_deg)
        self._turns = [(i, self._cumulative[i + 1], math.remainder(self._yaw[i + 1] - self._yaw[i], 2 * math.pi))
                       for i in range(len(self._yaw) - 1)
                       if abs(math.remainder(self._yaw[i + 1] - self._yaw[i], 2 * math.pi)) > limit]
        self._turn_rate = math.radians(settings.turn_rate_degps)

    def distances(self, s0_m: float, speed0_mps: float, leg: int = 0, yaw_now: float | None = None,
                  turn_begun: bool = False, speed_cap_mps: float = math.inf, start_turn: bool = False) -> np.ndarray:
        """Distances along the route (steps + 1,) at ``t_k + j step_s``, from ``s0_m`` at ``speed0_mps``."""
        return self._timeline(s0_m, speed0_mps, leg, yaw_now, turn_begun, speed_cap_mps, start_turn)[0]

    def needs_start_turn(self, yaw_now: float, leg: int) -> bool:
        """Whether a ship heading ``yaw_now`` is further off leg ``leg``'s heading than a turn in
        place's threshold (``turn_in_place_deg``): it turns in place onto the leg before it sails."""
        first = min(max(int(leg), 0), len(self._yaw) - 1)
        return abs(math.remainder(self._yaw[first] - float(yaw_now), 2 * math.pi)) > math.radians(
            self.settings.turn_in_place_deg)

    def start_turn_done(self, yaw_now: float, leg: int) -> bool:
        """Whether a start turn onto leg ``leg`` has left less than one step's turn (``turn_rate_degps``
        x ``step_s``): the rest is turned while sailing off at ``acceleration_mps2``."""
        first = min(max(int(leg), 0), len(self._yaw) - 1)
        return abs(math.remainder(self._yaw[first] - float(yaw_now), 2 * math.pi)) <= \
            self._turn_rate * self.settings.step_s

    def at_turn(self, s0_m: float, leg: int) -> bool:
        """Whether ``s0_m`` on leg ``leg`` is at a turn in place at that leg's end (it begins there)."""
        first = min(max(int(leg), 0), len(self._yaw) - 1)
        return any(i == first and sc - float(s0_m) <= 1e-6 for i, sc, _ in self._turns)

    def _timeline(self, s0_m: float, speed0_mps: float, leg: int, yaw_now: float | None,
                  turn_begun: bool = False, speed_cap_mps: float = math.inf,
                  start_turn: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
        """(distances (steps + 1,), headings during turns in place or None) at ``t_k + j step_s``.

        The speed along the route is ``v(s) = min(schedule(s), sqrt(v_start^2 + 2 a (s - s_start)),
        sqrt(2 a (s_turn - s)))``: the schedule (reachable braking by construction) capped by
        speeding up at ``a`` from the ship's speed (or from rest after a turn in place) and by
        braking to rest at the next turn in place; time is ``int ds / v`` on a grid dense near
        ``s0`` (where ``v`` may start at zero), midpoint speeds per interval, each turn in
        place adding ``|d yaw| / turn_rate`` at its waypoint.  ``turn_begun``: the turn at the
        end of ``leg`` has begun (:meth:`at_turn` was true on this leg): the ship is turning
        there wherever its projection is now, the waypoint held.  ``speed_cap_mps``: the speed
        along the route never above this over the whole horizon - the step's published limit
        (``guidance/speed_limit``), which the MPC's speed rows hold over its whole horizon: a
        reference faster than those rows sails ahead of a ship they hold back, and the MPC then
        bought speed by yawing (both |surge| and |sway| at the limit make the diagonal 1.4x
        faster: 17 degrees of heading swing and the hull 30 m outside the checked water, 40 m
        before an alongside berth's pre-berth point, bench/flown_vs_checked.py).  ``start_turn``:
        the ship turns in place onto the active leg from ``yaw_now`` at its projection first (a
        start heading far off the first leg, :meth:`needs_start_turn`), as the route check sweeps
        it (the hull rotated about the start); before, the reference set off along the leg with
        its heading stepped, and the ship turned 134 degrees while drifting 22 m off the start,
        the hull 21 m outside the checked water (an alongside case)."""
        st, sch = self.settings, self.schedule
        s0 = min(max(float(s0_m), 0.0), sch.total_m)
        v0 = max(float(speed0_mps), 0.0)
        first = min(max(int(leg), 0), len(self._yaw) - 1)
        if turn_begun:  # the turn waits for the ship: its waypoint held, however far the ship was set back
            s0 = max([s0, *(sc for i, sc, _ in self._turns if i == first)])
        horizon = self.steps * st.step_s
        reach = min(sch.total_m - s0, max(self._top_mps, v0) * horizon)
        t_grid = st.step_s * np.arange(self.steps + 1)
        # (leg ending there, distance, heading from, heading to) of each turn in place ahead
        turns = [(i, sc, self._yaw[i], self._yaw[i] + d) for i, sc, d in self._turns if i >= first and sc >= s0 - 1e-6]
        at_turn = bool(turns) and turns[0][0] == first and turns[0][1] - s0 <= 1e-6  # turning now
        if at_turn and yaw_now is not None:  # already turning: on from the ship's heading
            i, sc, y_from, y_to = turns[0]
            dyaw = y_to - y_from
            done = math.remainder(float(yaw_now) - y_from, 2 * math.pi)
            turns[0] = (i, sc, y_from + (min(max(done / dyaw, 0.0), 1.0) * dyaw if dyaw != 0.0 else 0.0), y_to)
        elif start_turn and yaw_now is not None:  # the ship turns onto its leg where it is, the shorter way
            y_to = self._yaw[first]
            turns.insert(0, (first - 1, s0, y_to - math.remainder(y_to - float(yaw_now), 2 * math.pi), y_to))
            at_turn = True
        if reach <= 1e-9 and not at_turn:
            return np.full(self.steps + 1, s0), None
        ahead = [t[1] for t in turns if s0 - 1e-6 <= t[1] <= s0 + reach]
        # the grid dense on both sides of each turn too, where the speed starts from or ends at rest
        near = [sc + side * TURN_GRID_M * self._unit for sc in ahead for side in (-1.0, 1.0)]
        s = np.concatenate([s0 + reach * self._unit, ahead, *near])
        s = np.unique(s[(s >= s0) & (s <= s0 + reach)])
        mid = 0.5 * (s[:-1] + s[1:])
        i = np.clip(np.searchsorted(self._grid, mid, side="right"), 1, len(self._grid) - 1)
        sched = np.minimum(sch.limit[i - 1], sch.limit[i])  # limit_at's value, for every midpoint
        sched = np.minimum(sched, max(float(speed_cap_mps), 0.0))  # never faster than the rows allow
        stops = np.array([t[1] for t in turns], dtype=float)
        start = np.full(len(mid), s0)
        v_start = np.full(len(mid), 0.0 if at_turn else v0)
        cap = np.full(len(mid), np.inf)
        if len(stops):
            behind = np.searchsorted(stops, mid, side="right") - 1  # the last turn before each midpoint
            after = behind >= 0
            start[after] = np.maximum(stops[behind[after]], s0)
            v_start[after] = 0.0
            nxt = behind + 1
            has_next = nxt < len(stops)
            cap[has_next] = np.sqrt(2.0 * st.acceleration_mps2 * np.maximum(stops[nxt[has_next]] - mid[has_next], 0.0))
        v = np.minimum(sched, np.sqrt(v_start * v_start + 2.0 * st.acceleration_mps2 * (mid - start)))
        v = np.maximum(np.minimum(v, cap), 1e-6)
        t = np.concatenate([[0.0], np.cumsum(np.diff(s) / v)])
        if not turns:
            return np.interp(t_grid, t, s), None  # past the grid's end (the berth, or beyond the reach): held
        # each turn in place: its waypoint held while the heading turns (nodes of time, distance, yaw)
        nodes_t, nodes_s, nodes_yaw = [0.0], [s0], [None]
        shift = 0.0
        k = 1
        for _, sc, y_from, y_to in turns:
            if sc > s[-1] + 1e-9:
                break
            end = max(k, int(np.searchsorted(s, sc - 1e-9, side="left")))  # the grid points before the turn
            nodes_t += (t[k:end] + shift).tolist()
            nodes_s += s[k:end].tolist()
            nodes_yaw += [None] * (end - k)
            k = end
            t_c = (t[k] if k < len(s) else t[-1]) + shift if sc > s0 + 1e-9 else 0.0
            dwell = abs(y_to - y_from) / self._turn_rate
            nodes_t += [t_c, t_c + dwell]
            nodes_s += [sc, sc]
            nodes_yaw += [y_from, y_to]
            if sc <= s0 + 1e-9:
                nodes_t[0], nodes_s[0], nodes_yaw[0] = nodes_t[1], nodes_s[1], nodes_yaw[1]
                del nodes_t[1], nodes_s[1], nodes_yaw[1]
            shift += dwell
            k += 1 if k < len(s) and abs(s[k] - sc) <= 1e-9 else 0
        nodes_t += (t[k:] + shift).tolist()
        nodes_s += s[k:].tolist()
        nodes_yaw += [None] * (len(s) - k)
        nt = np.array(nodes_t)
        dist = np.interp(t_grid, nt, np.array(nodes_s))
        # headings inside a turn's window (its two nodes) interpolated in time; NaN elsewhere (the legs')
        yaw = np.full(len(t_grid), np.nan)
        for a in [a for a, y in enumerate(nodes_yaw[:-1]) if y is not None]:  # the turns' nodes only
            if nodes_yaw[a + 1] is not None and nodes_s[a] == nodes_s[a + 1]:
                inside = (t_grid >= nt[a]) & (t_grid <= nt[a + 1])
                span = max(nt[a + 1] - nt[a], 1e-9)
                yaw[inside] = nodes_yaw[a] + (t_grid[inside] - nt[a]) / span * (nodes_yaw[a + 1] - nodes_yaw[a])
        return dist, yaw

    def poses(self, s0_m: float, leg: int, speed0_mps: float, yaw_now: float | None = None,
              turn_begun: bool = False, speed_cap_mps: float = math.inf, start_turn: bool = False) -> np.ndarray:
        """(steps + 1, 3) ``[x, y, yaw]`` (ENU) at ``t_k + j step_s``; ``leg`` the active leg
        (its waypoint index): the headings of the legs already left are never used again;
        ``yaw_now`` the ship's heading (a turn in place under way goes on from it);
        ``turn_begun``: the turn in place at the leg's end has begun; ``speed_cap_mps``: the step's
        speed limit along the route; ``start_turn``: turn onto the leg first (all: see :meth:`_timeline`)."""
        s, turning = self._timeline(s0_m, speed0_mps, leg, yaw_now, turn_begun, speed_cap_mps, start_turn)
        xy = self.schedule.position(s)
        total = self.schedule.total_m
        yaw = np.empty(len(s))
        first = min(max(int(leg), 0), len(self._yaw) - 1)
        for j, sj in enumerate(s.tolist()):
            if turning is not None and not math.isnan(turning[j]):
                yaw[j] = turning[j]
                continue
            if sj >= total - 1e-9:
                yaw[j] = self._berth_yaw
                continue
            i = first
            while i < len(self._yaw) - 1 and sj >= self._cumulative[i + 1]:
                i += 1
            yaw[j] = self._yaw[i]
        return np.column_stack([xy, np.unwrap(yaw)])
