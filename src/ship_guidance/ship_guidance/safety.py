"""Guidance's safety side: the corridor each step, and the thrust-authority abort. No ROS.

* Corridor (contract 5): :func:`ship_guidance.corridor.corridor` around the ship's outline
  and the route from its position through the waypoints still ahead.
* Abort (contract 6): on the last ``legs_checked`` legs before the berth (default: the whole
  route, so that the ship gives up in open water, not at the quay), when the MPC's thrust
  need at the berth heading exceeds
  ``share`` of the vessel's limit in any DOF (:meth:`SafetyMonitor.need_beyond_share`; the
  guidance block asks it of ``confirm_steps`` steps in a row, every need of each), the
  mission is ``aborted`` (:meth:`SafetyMonitor.abort`): the reference
  becomes a stand-off point, the route point with the most clearance within
  ``search_back_m`` behind the ship, held with the bow into the estimated current (the
  heading that needs the least thrust), and the run ends after ``hold_s`` of that.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely.geometry import LineString, Point

from ship_gnc_common.errors import ConfigError
from ship_gnc_common.param_specs import CONFIRM_STEPS_MAX
from ship_gnc_common.stack_config import ParamValue, coerce
from ship_gnc_common.stamps import all_finite
from ship_gnc_model.hull import hull_points
from ship_gnc_model.polygon import half_planes
from ship_guidance.corridor import (
    INSIDE_TOLERANCE_M,
    CorridorSettings,
    corridor,
    edge_boxes,
    obstacle_edges,
    obstacles_of,
    route_ahead,
    route_polyline,
)

DOFS = ("surge", "sway", "yaw")


@dataclass(frozen=True)
class SafetySettings:
    """``guidance`` parameters ``corridor.*`` and ``abort.*``."""

    corridor_enabled: bool
    corridor: CorridorSettings
    abort_enabled: bool
    abort_share: float
    abort_hold_s: float
    abort_search_back_m: float
    abort_current_heading_mps: float
    abort_legs_checked: int  # legs before the berth on which the need is checked (large: all)
    abort_confirm_steps: int  # consecutive steps whose needs all exceed the share before an abort


def safety_settings(p: dict[str, ParamValue], source: str, scenario=None) -> SafetySettings:
    """Read and check the parameters, with the scenario's ``guidance`` section over them (as
    :func:`ship_guidance.mission.build_mission` applies it); errors name the key."""
    if scenario is not None:
        p = {**p, **{k: coerce(v, p[k], scenario.source, f"scenario.guidance.{k}")
                     for k, v in scenario.guidance_overrides.items() if k in p}}
    def positive(key: str) -> float:
        value = float(p[key])
        if not (math.isfinite(value) and value > 0.0):
            raise ConfigError(source, key, f"must be > 0, got {value}")
        return value

    share = float(p["abort.share"])
    if not 0.0 < share <= 1.0:
        raise ConfigError(source, "abort.share", f"must be in (0, 1], got {share}")
    confirm = int(p["abort.confirm_steps"])
    if not 1 <= confirm <= CONFIRM_STEPS_MAX:
        raise ConfigError(source, "abort.confirm_steps", f"must be in [1, {CONFIRM_STEPS_MAX}] steps, got {confirm}")
    legs = int(p["abort.legs_checked"])
    if legs < 1:
        raise ConfigError(source, "abort.legs_checked", f"must be >= 1 (1: the berth leg only), got {legs}")
    cuts = int(p["corridor.max_cuts"])
    if cuts < 1:
        raise ConfigError(source, "corridor.max_cuts", f"must be >= 1, got {cuts}")
    reuse = int(p["corridor.reuse_steps"])
    if reuse < 0:
        raise ConfigError(source, "corridor.reuse_steps", f"must be >= 0 (0: grown every step), got {reuse}")
    reuse_clearance = float(p["corridor.reuse_clearance_m"])
    if not (math.isfinite(reuse_clearance) and reuse_clearance >= INSIDE_TOLERANCE_M):
        raise ConfigError(source, "corridor.reuse_clearance_m",
                          f"must be finite and >= {INSIDE_TOLERANCE_M:g} m, got {reuse_clearance}")
    return SafetySettings(
        corridor_enabled=bool(p["corridor.enabled"]),
        corridor=CorridorSettings(positive("corridor.lookahead_m"), positive("corridor.max_half_width_m"),
                                  positive("corridor.sample_spacing_m"), cuts, positive("corridor.lookahead_s"),
                                  positive("corridor.min_lookahead_m"), reuse, reuse_clearance),
        abort_enabled=bool(p["abort.enabled"]), abort_share=share, abort_hold_s=positive("abort.hold_s"),
        abort_search_back_m=positive("abort.search_back_m"),
        abort_current_heading_mps=positive("abort.current_heading_mps"),
        abort_legs_checked=legs, abort_confirm_steps=confirm)


@dataclass
class _GrownCorridor:
    """The last corridor grown, for reuse (see :meth:`SafetyMonitor.corridor`)."""

    vertices: np.ndarray
    normals: np.ndarray
    offsets: np.ndarray
    active: int  # the active waypoint it was grown for
    reused: int = 0  # steps it has been reused since


@dataclass(frozen=True)
class Abort:
    """Why and where the mission was aborted."""

    reason: str
    stand_off: tuple[float, float, float]  # x, y, yaw (ENU)


class SafetyMonitor:
    """Corridor per step and the abort decision, for one mission."""

    def __init__(self, settings: SafetySettings, harbour, waypoints, length_m: float, beam_m: float,
                 u_min: np.ndarray, u_max: np.ndarray, damping_matrix: np.ndarray | None = None,
                 compiled: bool = False) -> None:
        self.settings = settings
        # the corridor's cut loop compiled by numba (the same cuts to the bit, tested; loading it
        # costs a node ~0.5 s of start-up, so the direct simulator asks for it and nodes do not)
        self.compiled = compiled
        self.harbour = harbour
        self.obstacles = obstacles_of(harbour.land, list(harbour.quays))
        self.edges = obstacle_edges(self.obstacles)  # the corridor's cuts, once per map
        self.edge_bounds = edge_boxes(self.edges)
        self.waypoints = list(waypoints)
        self._ahead: dict[int, tuple[np.ndarray, list]] = {}  # the waypoints from index k on: (K, 2) and tuples
        self.length_m, self.beam_m = float(length_m), float(beam_m)
        self.u_min, self.u_max = np.asarray(u_min, dtype=float), np.asarray(u_max, dtype=float)
        self._u_min, self._u_max = self.u_min.tolist(), self.u_max.tolist()
        self.damping = None if damping_matrix is None else np.asarray(damping_matrix, dtype=float)
        self.corridor_failures = 0
        self.corridor_reused = 0  # steps answered with the last corridor (reuse rule below)
        self._grown: _GrownCorridor | None = None
        self.aborted: Abort | None = None

    def corridor(self, x: float, y: float, yaw: float, active: int,
                 speed_limit_mps: float = math.inf) -> np.ndarray | None:
        """Corridor vertices (ENU) for the pose and the waypoints from ``active`` on; None when
        disabled or when no free region can be grown (counted).

        The route is covered for ``lookahead_s`` at the speed limit (at least ``min_lookahead_m``,
        at most ``lookahead_m``): slow near the berth, the seed stays short, so a turn short of
        the quay is not cut off by the quay's line further on (one convex region cannot hold both).

        Reuse (``corridor.reuse_steps`` > 0): the last grown corridor answers again, for at most
        that many steps in a row, when the active waypoint is the same and the ship's outline and
        this step's route ahead lie at least ``reuse_clearance_m`` inside it (their vertices do:
        the region is convex, so every point between them does too).  Safe:
        it was grown from the same map as a convex region that no obstacle enters, so it is free
        water; convex and holding every seed point, it holds this step's whole seed (their convex
        hull), as a newly grown corridor would.  It never admits land; what it may give up is
        room a new one would have grown beside the ship, so it is regrown after ``reuse_steps``
        steps, on every waypoint switch, and as soon as the seed comes nearer to its edge than
        ``reuse_clearance_m``: near quays and banks, where the MPC's corridor rows act, every
        step grows its own (as with ``reuse_steps`` 0), only open water reuses.
        """
        if not self.settings.corridor_enabled:
            return None
        ahead = self._ahead.get(active)
        if ahead is None:
            wps = [(w.x_m, w.y_m) for w in self.waypoints[active:]]
            ahead = self._ahead[active] = (np.array(wps, dtype=float).reshape(-1, 2), wps)
        cs = self.settings.corridor
        reach = min(cs.lookahead_m, max(cs.min_lookahead_m, speed_limit_mps * cs.lookahead_s))
        outline = hull_points(x, y, yaw, self.length_m, self.beam_m)
        grown = self._grown
        if grown is not None and grown.active == active and grown.reused < cs.reuse_steps:
            # the outline's and the route's vertices inside a convex region: all of hull and route are
            seed = np.array(outline + route_polyline(x, y, ahead[1], reach))
            if float((seed @ grown.normals.T - grown.offsets).max()) <= -cs.reuse_clearance_m:
                grown.reused += 1
                self.corridor_reused += 1
                return grown.vertices
        self._grown = None
        path = route_ahead(np.array([x, y]), ahead[0], reach, cs.sample_spacing_m)
        try:
            vertices = corridor(self.obstacles, shapely.polygons(outline), path, cs, self.edges, self.edge_bounds,
                                compiled=self.compiled)
        except ValueError:
            self.corridor_failures += 1
            return None
        if cs.reuse_steps > 0:
            vertices.flags.writeable = False  # answered again as it is: nobody may change it
            self._grown = _GrownCorridor(vertices, *half_planes(vertices), active)
        return vertices

    def current_of_need(self, need_frd: np.ndarray) -> np.ndarray | None:
        """The current (NED, m/s) that the need at the berth heading answers, through the
        linear damping (``need = D (-c_b)``): all that ``mpc/thrust_need`` carries."""
        if self.damping is None:
            return None
        c_b = -np.linalg.solve(self.damping, np.asarray(need_frd, dtype=float))[:2]
        berth = self.waypoints[-1]
        psi = 0.5 * math.pi - berth.yaw_rad  # the berth heading, NED
        c, s = math.cos(psi), math.sin(psi)
        return np.array([c * c_b[0] - s * c_b[1], s * c_b[0] + c * c_b[1]])

    def check_need(self, need_frd: np.ndarray, active: int, x: float, y: float) -> Abort | None:
        """Abort when, near or on the final approach, a DOF needs more than the share of its limit."""
        reason = self.need_beyond_share(need_frd, active)
        return None if reason is None else self.abort(reason, need_frd, active, x, y)

    def need_beyond_share(self, need_frd: np.ndarray, active: int) -> str | None:
        """Why ``need_frd`` asks for an abort on leg ``active`` (a DOF beyond the share of its
        limit, near or on the final approach), in words; None when it does not (or the
        mission is already aborted, or the check is off)."""
        if self.aborted is not None or not self.settings.abort_enabled:
            return None
        need = np.asarray(need_frd, dtype=float)
        if need.shape != (3,) or not all_finite(need):
            return None
        if active < len(self.waypoints) - self.settings.abort_legs_checked:  # not yet near the berth
            return None
        # three numbers: the share per DOF in Python floats (the same division), argmax's first maximum
        values = need.tolist()
        limit = [hi if v >= 0.0 else -lo for v, hi, lo in zip(values, self._u_max, self._u_min)]
        share = [abs(v) / lim for v, lim in zip(values, limit)]
        worst = share.index(max(share))
        if share[worst] <= self.settings.abort_share:
            return None
        return (f"thrust authority: {DOFS[worst]} needs {abs(need[worst]):.4g} of {limit[worst]:.4g} "
                f"({share[worst]:.0%} > {self.settings.abort_share:.0%}) to hold the berth")

    def abort(self, reason: str, need_frd: np.ndarray, active: int, x: float, y: float) -> Abort:
        """Abort the mission for ``reason``: the stand-off point from the ship at (x, y)."""
        need = np.asarray(need_frd, dtype=float)
        self.aborted = Abort(reason, self.stand_off(x, y, active, self.current_of_need(need)))
        return self.aborted

    def stand_off(self, x: float, y: float, active: int, current_ned: np.ndarray | None) -> tuple[float, float, float]:
        """The route point behind the ship (within ``search_back_m``) with the most clearance,
        headed into the current (else along the route)."""
        pts = [(w.x_m, w.y_m) for w in self.waypoints[:max(active, 1)]] + [(x, y)]
        if len(pts) < 2:
            pts = [(x, y), (x, y)]
        line = LineString(pts[::-1]) if len(pts) > 1 else None  # from the ship backwards
        best, best_clear = (x, y), -1.0
        length = min(float(line.length), self.settings.abort_search_back_m) if line is not None else 0.0
        for d in np.linspace(0.0, length, max(2, int(length / 10.0) + 1)):
            p = line.interpolate(float(d))
            clear = float(self.obstacles.distance(p))
            if clear > best_clear:
                best, best_clear = (p.x, p.y), clear
        if current_ned is not None and math.hypot(*current_ned) >= self.settings.abort_current_heading_mps:
            east, north = float(current_ned[1]), float(current_ned[0])
            yaw = math.atan2(-north, -east)  # bow toward where the current comes from
        else:
            w = self.waypoints[max(active - 1, 0)]
            yaw = w.yaw_rad
        return best[0], best[1], yaw

    def clearance(self, x: float, y: float) -> float:
        """Distance (m) from a point to land and quays."""
        return float(self.obstacles.distance(Point(x, y)))
