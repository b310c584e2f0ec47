"""How a docking run ends: the one table of outcomes and exit codes, and the pure judge of
hull contact and docked (no rclpy; the graph's ``ship-gnc run`` and the direct simulator
both use it).

Exit codes of ``ship-gnc run`` (TEAM contract 8)::

    0 docked            within tolerance, and the hull never touched land or a quay
    1 time limit        the scenario's time limit passed first
    2 bad input         refused before any node starts (one line naming file, key, range)
    3 node failed       a node died or froze (named)
    4 collision         the hull polygon touched land or a quay on some plant step
    5 aborted           thrust authority too small: guidance held station (reason given)
    6 recorder failed   disk full, permission (bag finalised as far as possible)
    7 interference      a foreign publisher or a second clock on the graph's topics

The judge checks the hull polygon (``ship_gnc_model.hull.hull_polygon``) on **every** plant step against the
land and every quay of the map.  Once any contact happened, ``docked`` can never be the
outcome: a ship that scraped a quay on its way in is not docked.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import shapely
from shapely.geometry import Point
from shapely.prepared import prep

from ship_gnc_model.hull import hull_polygon

DOCKED = "docked"
TIME_LIMIT = "time limit"
BAD_INPUT = "bad input"
NODE_FAILED = "node failed"
COLLISION = "collision"
ABORTED = "aborted"
RECORDER_FAILED = "recorder failed"
INTERFERENCE = "interference"

EXIT_CODES: dict[str, int] = {
    DOCKED: 0,
    TIME_LIMIT: 1,
    BAD_INPUT: 2,
    NODE_FAILED: 3,
    COLLISION: 4,
    ABORTED: 5,
    RECORDER_FAILED: 6,
    INTERFERENCE: 7,
}
EXIT_DOCKED, EXIT_TIME_LIMIT, EXIT_BAD_INPUT, EXIT_NODE_FAILED = 0, 1, 2, 3
EXIT_COLLISION, EXIT_ABORTED, EXIT_RECORDER_FAILED, EXIT_INTERFERENCE = 4, 5, 6, 7


def exit_code(outcome: str) -> int:
    """The exit code of an outcome name (its first words: ``"collision: ..."`` is a collision).

    Raises KeyError for a name outside the table, so a new outcome is added here first.
    """
    for name, code in EXIT_CODES.items():
        if outcome == name or outcome.startswith(name + ":") or outcome.startswith(name + " ("):
            return code
    raise KeyError(f"unknown outcome {outcome!r}; known: {sorted(EXIT_CODES)}")


@dataclass(frozen=True)
class Contact:
    """The first plant step on which the hull touched something."""

    t_s: float
    x_m: float
    y_m: float
    yaw_rad: float
    obstacle: str  # "land", "quay 3" or "pose not finite"
    since_s: float | None = None  # set when the contact lies between two plant steps (swept hull)

    def describe(self) -> str:
        """One line for the outcome: what was touched, where and when (sim time)."""
        if self.obstacle == "pose not finite":
            return f"the ship's pose is not finite at t = {self.t_s:.1f} s"
        when = f"at t = {self.t_s:.1f} s" if self.since_s is None else \
            f"between t = {self.since_s:.1f} and {self.t_s:.1f} s"
        return f"the hull touches {self.obstacle} {when} (x {self.x_m:.1f} m, y {self.y_m:.1f} m)"


class HullJudge:
    """Hull-polygon contact against land and quays, on every step it is given.

    Between two steps (10 s apart by default: 25 m at cruise) the hull sweeps the water in
    between, so a step is judged by the hull swept from the previous pose: the convex hull
    of the two outlines, widened by the bulge of a turning corner (at most
    ``radius * dpsi^2 / 8`` off the chord) and of a path turning by ``dpsi`` over its chord
    ``c`` (``c * dpsi / 8``).  A contact found only there is reported between
    the two steps.

    Cheap between contacts without changing the answer: after an exact shapely check the
    judge knows the hull's clearance ``c``.  Every hull point lies within ``radius`` of the
    ship's reference point, so a translation by ``d`` and a turn by ``dpsi`` move any hull
    point by at most ``d + radius * |dpsi|``, on the way as well as at the end; while that
    bound is below ``c`` no contact is possible and the polygon test is skipped.  Likewise
    the swept water is built only when the hull's clearance at the new pose does not exceed
    that bound plus the bulge (:meth:`_sweep_reach`): farther from everything, it cannot touch.
    """

    def __init__(self, land: shapely.Geometry, quays, length_m: float, beam_m: float) -> None:
        self.length_m, self.beam_m = float(length_m), float(beam_m)
        self._land = land if land is not None and not land.is_empty else None
        self._land_prep = prep(self._land) if self._land is not None else None
        self._quays = [q for q in quays if not q.is_empty]
        self._quays_prep = [prep(q) for q in self._quays]
        # every hull vertex lies within this distance of (x, y): the bow is at L/2 on the
        # centre line, the aft corners at hypot(L/2, B/2)
        self.radius_m = math.hypot(0.5 * self.length_m, 0.5 * self.beam_m)
        self.contact: Contact | None = None
        self.min_clearance_m = math.inf
        self.checks = 0
        self._anchor: tuple[float, float, float, float] | None = None  # (x, y, yaw, clearance)
        self._previous: tuple[float, float, float, float] | None = None  # (t, x, y, yaw) of the last step

    @classmethod
    def for_map(cls, harbour, length_m: float, beam_m: float) -> HullJudge:
        """A judge over a :class:`ship_guidance.harbour_map.HarbourMap`."""
        return cls(harbour.land, harbour.quays, length_m, beam_m)

    def step(self, t_s: float, x: float, y: float, yaw: float) -> Contact | None:
        """Judge one plant step; returns the first contact (also kept in ``contact``)."""
        if not (math.isfinite(x) and math.isfinite(y) and math.isfinite(yaw)):
            if self.contact is None:
                self.contact = Contact(t_s, x, y, yaw, "pose not finite")
            return self.contact
        previous, self._previous = self._previous, (t_s, x, y, yaw)
        if self._anchor is not None:
            ax, ay, ayaw, free = self._anchor
            turn = abs(math.remainder(yaw - ayaw, math.tau))
            if math.hypot(x - ax, y - ay) + self.radius_m * turn < free:
                return self.contact
        self.checks += 1
        hull = hull_polygon(x, y, yaw, self.length_m, self.beam_m)
        touched, since, clearance = self._touched(hull), None, None
        if touched is None and previous is not None:
            clearance = self._clearance(hull)
            if clearance <= self._sweep_reach(previous[1:], x, y, yaw):  # else the swept water is clear too
                touched, since = self._touched(self._swept(previous[1:], yaw, hull)), previous[0]
        if touched is not None:
            self.min_clearance_m = 0.0
            self._anchor = None
            if self.contact is None:
                self.contact = Contact(t_s, x, y, yaw, touched, since)
            return self.contact
        if clearance is None:
            clearance = self._clearance(hull)
        self.min_clearance_m = min(self.min_clearance_m, clearance)
        self._anchor = (x, y, yaw, clearance) if clearance > 0.0 else None
        return self.contact

    def _swept(self, previous: tuple[float, float, float], yaw: float, hull: shapely.Geometry) -> shapely.Geometry:
        """The water the hull sweeps from the ``previous`` pose (x, y, yaw) to ``hull`` at ``yaw``."""
        before = hull_polygon(*previous, self.length_m, self.beam_m)
        swept = shapely.convex_hull(shapely.union(before, hull))
        turn = abs(math.remainder(yaw - previous[2], math.tau))
        # a corner turning about the reference point leaves the chord by at most radius * turn^2 / 8,
        # and the reference point on an arc turning by `turn` over a chord c by at most c * turn / 8
        chord = math.hypot(shapely.get_x(hull.centroid) - shapely.get_x(before.centroid),
                           shapely.get_y(hull.centroid) - shapely.get_y(before.centroid))
        bulge = (self.radius_m * turn + chord) * turn / 8.0
        return swept.buffer(bulge, quad_segs=2) if bulge > 1e-9 else swept

    def _sweep_reach(self, previous: tuple[float, float, float], x: float, y: float, yaw: float) -> float:
        """How far (m) the water :meth:`_swept` from ``previous`` to the pose reaches beyond the hull
        at the pose: a hull point moves by at most ``d + radius * dpsi`` (so the convex hull of the
        two outlines lies that close to the second, which is convex), plus the bulge, whose chord
        (the centroids' distance) is at most the same; with 1e-6 m for rounding.  A hull whose
        clearance exceeds it cannot touch anything on the way."""
        turn = abs(math.remainder(yaw - previous[2], math.tau))
        move = math.hypot(x - previous[0], y - previous[1]) + self.radius_m * turn
        return move + (self.radius_m * turn + move) * turn / 8.0 + 1e-6

    def _touched(self, hull) -> str | None:
        if self._land_prep is not None and self._land_prep.intersects(hull):
            return "land"
        for i, q in enumerate(self._quays_prep):
            if q.intersects(hull):
                return f"quay {i}"
        return None

    def _clearance(self, hull) -> float:
        distances = [hull.distance(q) for q in self._quays]
        if self._land is not None:
            distances.append(hull.distance(self._land))
        return float(min(distances)) if distances else math.inf

    @property
    def touched(self) -> bool:
        """True once any contact happened (then ``docked`` is never the outcome)."""
        return self.contact is not None


def final_outcome(contact: Contact | None, docked: bool, *, aborted_reason: str | None = None) -> tuple[str, int]:
    """The outcome line and exit code of a run that reached its end of simulation.

    A contact wins over everything (``docked`` is never reported after a contact); then
    docked, then aborted; otherwise the time limit.
    """
    if contact is not None:
        return f"{COLLISION}: {contact.describe()}", EXIT_COLLISION
    if docked:
        return DOCKED, EXIT_DOCKED
    if aborted_reason is not None:
        return f"{ABORTED}: {aborted_reason}", EXIT_ABORTED
    return TIME_LIMIT, EXIT_TIME_LIMIT


def point_clearance(harbour, x: float, y: float) -> float:
    """Distance (m) from a point to the nearest land or quay (a helper for tests and reports)."""
    return harbour.clearance(Point(x, y))


@dataclass(frozen=True)
class BerthCheck:
    """The berth (ENU x, y, ROS yaw) and the docking tolerance, judged on ground truth."""

    x_m: float
    y_m: float
    yaw_rad: float
    position_m: float
    heading_rad: float

    def within(self, x: float, y: float, yaw: float) -> bool:
        """True when the pose lies within the tolerance of the berth."""
        turn = math.remainder(yaw - self.yaw_rad, math.tau)
        return math.hypot(x - self.x_m, y - self.y_m) < self.position_m and abs(turn) < self.heading_rad

    @classmethod
    def for_mission(cls, mission) -> BerthCheck:
        """From a planned :class:`ship_guidance.mission.Mission`: its berth and docking criterion."""
        berth, docking = mission.route.waypoints[-1], mission.settings.docking
        return cls(berth.x_m, berth.y_m, berth.yaw_rad, docking.position_m, docking.heading_rad)
