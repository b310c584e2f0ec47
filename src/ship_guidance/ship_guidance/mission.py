"""Scenario + parameters -> the planned route, its speed schedule and a switcher: one function,
used by the guidance node and by ``ship-gnc run`` (which checks everything before any node starts)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np

from ship_gnc_common import frames
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.stack_config import ParamValue, coerce, resolve_scenario_file, resolve_vessel_file
from ship_gnc_model.vessel import Vessel, load_vessel
from ship_guidance.berthing import BerthingSettings, heading_for_side, heading_into_current, plan_berthing
from ship_guidance.hull_sweep import ObstacleIndex, describe
from ship_guidance.passages import Passage, narrowest_passage, side_distances
from ship_guidance.planner_limits import check_planner_work
from ship_guidance.scenario import Scenario, load_scenario
from ship_guidance.settings import GuidanceSettings, docking_problem, guidance_settings, planner_settings
from ship_guidance.speed_schedule import SpeedSchedule, SpeedZone
from ship_guidance.switcher import WaypointSwitcher, tolerance_schedule
from ship_guidance.voronoi_planner import PlannerSettings, PlanningError, Route

PASSAGE_REPLANS = 3  # narrow passages closed, one after another, before the route is refused
LINE_UP_KINDS = ("entry", "approach", "pre_berth")  # where the ship lines up on the berth line (or abeam of it)


@dataclass(frozen=True)
class Mission:
    """Everything guidance needs at run time."""

    scenario: Scenario
    vessel: Vessel
    route: Route
    settings: GuidanceSettings
    speed_schedule: SpeedSchedule
    time_limit_s: float  # the scenario's limits.time_s, or what the route and schedule need
    warnings: list[str] = field(default_factory=list)  # e.g. a given time limit shorter than the route needs

    def switcher(self) -> WaypointSwitcher:
        """A fresh switcher over the route with the preset's tolerance schedule; the points where
        the ship lines up on the berth line (entry and approach) take the tighter line-up
        tolerances, so the ship starts the run along a wall or into a basin aligned."""
        wps = self.route.waypoints
        n = len(wps) - 1
        position = tolerance_schedule(self.settings.position_tolerances_m, n)
        yaw = tolerance_schedule(self.settings.yaw_tolerances_rad, n)
        for i, w in enumerate(wps[:-1]):
            if w.kind in LINE_UP_KINDS:
                position[i] = min(position[i], self.settings.line_up_position_tolerance_m)
                yaw[i] = min(yaw[i], self.settings.line_up_yaw_tolerance_rad)
        return WaypointSwitcher(wps, self.scenario.start[:2], position, yaw, self.settings.docking)


def speed_zones(scenario: Scenario) -> tuple[SpeedZone, ...]:
    """The map's speed zones (contract 4: ``HarbourMap.speed_zones``, parsed and validated by the
    map loader: polygons with ``max_speed_mps``)."""
    return tuple(scenario.harbour.speed_zones)


def required_time_s(schedule: SpeedSchedule, settings: GuidanceSettings) -> float:
    """Sim seconds the mission needs: sailing the route at the schedule, then the docking hold."""
    return schedule.time_needed_s() + settings.docking.hold_s


def time_limit(scenario: Scenario, schedule: SpeedSchedule, settings: GuidanceSettings) -> tuple[float, list[str]]:
    """The run's time limit and warnings: the scenario's ``limits.time_s`` when it gives one (a
    warning when that is shorter than the schedule needs), else ``time_limit_factor`` x the need."""
    need = required_time_s(schedule, settings)
    if scenario.time_limit_given:
        warnings = []
        if scenario.time_limit_s < need:
            warnings.append(f"{scenario.source}: scenario.limits.time_s = {scenario.time_limit_s:.0f} s is shorter "
                            f"than the {need:.0f} s the route needs at the speed schedule ({schedule.total_m:.0f} m; "
                            "guidance speed.*): the run will likely end on the time limit")
        return float(scenario.time_limit_s), warnings
    return settings.time_limit_factor * need, []


def berth_planner_settings(scenario: Scenario, planner: PlannerSettings) -> PlannerSettings:
    """The berth's own approach (contract 7: ``approach: ahead | astern``, ``approach_length_m``)
    over the guidance parameters, when the scenario's berth gives them (an ``ahead`` berth, the
    loader's default, leaves the guidance parameter ``approach`` as it is)."""
    changes: dict[str, object] = {}
    if scenario.berth_approach != "ahead":
        changes["approach"] = scenario.berth_approach
    if scenario.approach_length_m is not None:
        changes["approach_distance_m"] = float(scenario.approach_length_m)
    return dataclasses.replace(planner, **changes) if changes else planner


def resolved_berth(scenario: Scenario, planner: PlannerSettings, b: BerthingSettings) -> tuple[float, float, float]:
    """The berth pose with the heading its ``side`` asks for (``port``/``starboard``: the given
    heading or its reverse, whichever puts that side to the quay; ``either``: into the
    scenario's current when it has one, else as given)."""
    x, y, yaw = scenario.berth
    side = scenario.berth_side
    if side in ("port", "starboard"):
        reach = b.quay_detect_beams * planner.beam_m
        out = heading_for_side(ObstacleIndex(scenario.harbour), planner.hull.length_m, planner.beam_m,
                               scenario.berth, side, reach)
        if out is None:
            raise ConfigError(scenario.source, "scenario.berth.side",
                              f"{side} side to: no quay or bank lies within {reach:.0f} m abeam of the berth "
                              "(guidance berthing.quay_detect_beams); move the berth or leave side out")
        return (x, y, out)
    if side == "either":
        speed = float(scenario.plant_overrides.get("current.speed_mps", 0.0))
        if speed > 0.0:
            toward = frames.ned_heading_to_enu_yaw(math.radians(float(
                scenario.plant_overrides.get("current.set_toward_deg", 0.0))))
            return (x, y, heading_into_current(yaw, toward))
    return (x, y, yaw)


def check_map_digest(scenario: Scenario, expected: str) -> None:
    """Refuse a map that is not the one the run checked (``map_sha256``, "" = not checked):
    the judge of ``ship-gnc run`` and the launch's supervisor built their map from the file
    before this process read it, and a file changed in between would give guidance other land."""
    if expected and expected != scenario.harbour.digest:
        raise ConfigError(str(scenario.map_path), "", f"the map is not the one the run checked (sha256 "
                                                      f"{scenario.harbour.digest[:12]}..., the run's "
                                                      f"{expected[:12]}...): the file changed since; start again")


def too_narrow(index: ObstacleIndex, route: Route, planner: PlannerSettings, min_width_beams: float) -> Passage | None:
    """The route's narrowest passage when it is narrower than ``min_width_beams`` beams (outside
    the berthing stretch: ``slow_zone_m`` from the start and from the berth, and the sideways
    leg), else None."""
    if min_width_beams <= 0.0:
        return None
    pts = route.points
    sideways = float(np.sum(np.hypot(*np.diff(pts[:-1], axis=0).T))) if route.lateral else math.inf
    need = min_width_beams * planner.beam_m
    narrow = narrowest_passage(index, pts, need, planner.slow_zone_m, sideways_from_m=sideways)
    return narrow if narrow is not None and narrow.width_m < need - 1e-9 else None


def plan_sized_route(scenario: Scenario, planner: PlannerSettings, settings: GuidanceSettings,
                     index: ObstacleIndex) -> Route:
    """The route and its berthing manoeuvre, through no passage narrower than
    ``passage.min_width_beams`` beams: a route through one is re-planned on the map with that
    passage closed by a line across it (the same planner and checks; the closures only add
    obstacles), up to ``PASSAGE_REPLANS`` passages; where no route avoids them the first is named
    in the refusal."""
    k = settings.passage_min_width_beams
    try:
        route = plan_berthing(scenario.harbour, scenario.start, scenario.berth, planner, settings.berthing,
                              scenario.berth_manoeuvre)
    except PlanningError as exc:
        raise PlanningError(f"{exc}{_blocking_passage(scenario, planner, settings, index)}") from None
    narrow = first = too_narrow(index, route, planner, k)
    barriers = []
    while narrow is not None and len(barriers) < PASSAGE_REPLANS:
        barriers.append(narrow.barrier())
        closed = dataclasses.replace(scenario.harbour, quays=[*scenario.harbour.quays, *barriers])
        try:
            route = plan_berthing(closed, scenario.start, scenario.berth, planner, settings.berthing,
                                  scenario.berth_manoeuvre)
        except PlanningError:
            break  # no route avoids the passages closed so far
        narrow = too_narrow(index, route, planner, k)  # measured on the map itself
    if narrow is None:
        return route
    narrow = first
    raise PlanningError(
        f"the passage at {describe(narrow.xy)} ({narrow.along_m:.0f} m along the route) is {narrow.width_m:.0f} m "
        f"wide across the route ({narrow.width_m / planner.beam_m:.2f} beams), narrower than guidance "
        f"passage.min_width_beams {k:g} x beam {planner.beam_m:g} m = {k * planner.beam_m:.0f} m, and no route "
        "avoids it: widen the passage on the map or lower passage.min_width_beams")


def _blocking_passage(scenario: Scenario, planner: PlannerSettings, settings: GuidanceSettings,
                      index: ObstacleIndex) -> str:
    """For a refusal: the narrowest passage of the route that plans with the safety margin
    lowered to the berth margin (a diagnostic only, never sailed), when it is narrower than the
    route needs (twice the planner's edge clearance, or ``passage.min_width_beams`` beams); else ''."""
    low = dataclasses.replace(planner, safety_margin_m=min(planner.safety_margin_m, planner.berth_margin_m))
    try:
        route = plan_berthing(scenario.harbour, scenario.start, scenario.berth, low, settings.berthing,
                              scenario.berth_manoeuvre)
    except PlanningError:
        return ""
    need = max(2.0 * planner.required_clearance_m, settings.passage_min_width_beams * planner.beam_m)
    narrow = too_narrow(index, route, planner, need / planner.beam_m)
    if narrow is None:
        return ""
    return (f"; the passage at {describe(narrow.xy)} ({narrow.along_m:.0f} m along the route found with "
            f"safety_margin_m lowered to berth_margin_m) is {narrow.width_m:.0f} m wide across the route "
            f"({narrow.width_m / planner.beam_m:.2f} beams), narrower than the {need:.0f} m a route needs there "
            "(2 x (half beam + safety_margin_m), and guidance passage.min_width_beams x beam)")


# the speed schedule's grid (route length / speed.grid_m): 10^5 points is a 20 km route at 0.2 m (the
# default is 5 m); speed.grid_m = 1e-4 m made a 70 m route's schedule 700,000 points, its run 8x slower
MAX_SCHEDULE_POINTS = 100_000


def check_schedule_points(points, grid_m: float, source: str) -> None:
    """Refuse a speed grid that would make the route's schedule more than MAX_SCHEDULE_POINTS."""
    length = float(np.sum(np.hypot(*np.diff(np.asarray(points, dtype=float), axis=0).T)))
    if length / grid_m > MAX_SCHEDULE_POINTS:
        raise ConfigError(source, "speed.grid_m", f"the route's {length:.0f} m at {grid_m:g} m make "
                          f"{length / grid_m:.3g} schedule points, more than {MAX_SCHEDULE_POINTS:,}: must be >= "
                          f"{length / MAX_SCHEDULE_POINTS:.3g} m")


def build_mission(params: dict[str, ParamValue], source: str) -> Mission:
    """Load the scenario named by ``params['scenario']``, apply its ``guidance`` section over
    the parameters (the scenario is the file a user edits for a harbour, so it wins), load
    the vessel, plan the route and its speed schedule.

    Raises ConfigError for bad files or values and for a route that cannot be planned
    (the message names the cause and place: start or berth on land, a turn without room, ...).
    """
    scenario = load_scenario(resolve_scenario_file(str(params["scenario"])))
    check_map_digest(scenario, str(params.get("map_sha256", "") or ""))
    merged = dict(params)
    for name, value in scenario.guidance_overrides.items():
        if name not in params:
            raise ConfigError(scenario.source, f"scenario.guidance.{name}", "unknown guidance parameter")
        merged[name] = coerce(value, params[name], scenario.source, f"scenario.guidance.{name}")
    settings = guidance_settings(merged, source)
    vessel = load_vessel(resolve_vessel_file(scenario.vessel))
    docking = docking_problem(settings.docking, vessel.length_m, vessel.beam_m)
    if docking is not None:
        raise ConfigError(source, *docking)  # a scenario's value is named by its key (ScenarioNamed)
    planner = berth_planner_settings(scenario, planner_settings(merged, vessel.beam_m, source, vessel.length_m))
    overridden = "sample_spacing_m" in scenario.guidance_overrides or "frame_padding_m" in scenario.guidance_overrides
    berth = resolved_berth(scenario, planner, settings.berthing)
    if berth != scenario.berth:
        scenario = dataclasses.replace(scenario, berth=berth)
    # a land of very many vertices is planned on its conservative outline (a superset of it:
    # clearances measured there are at most the true ones); the mission keeps the map as loaded
    outline = scenario.harbour.for_planning(planner.simplify_tolerance_m, planner.simplify_above_vertices)
    check_planner_work(outline, scenario.start, scenario.berth, planner.sample_spacing_m,
                       planner.frame_padding_m, scenario.source if overridden else source,
                       "scenario.guidance.sample_spacing_m" if overridden else "sample_spacing_m")
    index = ObstacleIndex(outline)  # passage widths on the outline too: never wider than the true ones
    try:
        route = plan_sized_route(dataclasses.replace(scenario, harbour=outline), planner, settings, index)
    except PlanningError as exc:
        raise ConfigError(scenario.source, "scenario", str(exc)) from None
    reach = 2.0 * max(settings.speed.narrow_width_beams, settings.passage_min_width_beams) * vessel.beam_m

    def sides(xy, headings):
        return side_distances(index, xy, headings, reach)

    check_schedule_points(route.points, settings.speed.grid_m, source)
    schedule = SpeedSchedule(route.points, settings.speed, vessel.length_m, speed_zones(scenario),
                             settings.lateral_leg if route.lateral else None, sides, vessel.beam_m)
    limit, warnings = time_limit(scenario, schedule, settings)
    return Mission(scenario, vessel, route, settings, schedule, limit, warnings)
