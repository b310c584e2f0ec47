"""Scenario + parameters -> the planned route, its speed schedule and a switcher: one function,
used by the guidance node and by ``ship-gnc run`` (which checks everything before any node starts)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

from ship_gnc_common import frames
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.stack_config import ParamValue, coerce, resolve_scenario_file, resolve_vessel_file
from ship_gnc_model.vessel import Vessel, load_vessel
from ship_guidance.berthing import BerthingSettings, heading_for_side, heading_into_current, plan_berthing
from ship_guidance.hull_sweep import ObstacleIndex
from ship_guidance.passages import free_widths
from ship_guidance.planner_limits import check_planner_work
from ship_guidance.scenario import Scenario, load_scenario
from ship_guidance.settings import GuidanceSettings, guidance_settings, planner_settings
from ship_guidance.speed_schedule import SpeedSchedule, SpeedZone
from ship_guidance.switcher import WaypointSwitcher, tolerance_schedule
from ship_guidance.voronoi_planner import PlannerSettings, PlanningError, Route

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
    try:
        route = plan_berthing(outline, scenario.start, scenario.berth, planner, settings.berthing,
                              scenario.berth_manoeuvre)
    except PlanningError as exc:
        raise ConfigError(scenario.source, "scenario", str(exc)) from None
    index = ObstacleIndex(outline)
    reach = 2.0 * settings.speed.narrow_width_beams * vessel.beam_m

    def widths(xy, headings):
        return free_widths(index, xy, headings, reach)

    schedule = SpeedSchedule(route.points, settings.speed, vessel.length_m, speed_zones(scenario),
                             settings.lateral_leg if route.lateral else None, widths, vessel.beam_m)
    limit, warnings = time_limit(scenario, schedule, settings)
    return Mission(scenario, vessel, route, settings, schedule, limit, warnings)
