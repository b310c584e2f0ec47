"""Scenario + parameters -> the planned route and a switcher: one function, used by the
guidance node and by ``ship-gnc run`` (which checks everything before any node starts)."""

from __future__ import annotations

from dataclasses import dataclass

from ship_gnc_common.errors import ConfigError
from ship_gnc_common.stack_config import ParamValue, coerce, resolve_scenario_file, resolve_vessel_file
from ship_gnc_common.vessel import Vessel, load_vessel
from ship_guidance.planner_limits import check_planner_work
from ship_guidance.scenario import Scenario, load_scenario
from ship_guidance.settings import GuidanceSettings, guidance_settings, planner_settings
from ship_guidance.switcher import WaypointSwitcher, tolerance_schedule
from ship_guidance.voronoi_planner import PlanningError, Route, plan_route


@dataclass(frozen=True)
class Mission:
    """Everything guidance needs at run time."""

    scenario: Scenario
    vessel: Vessel
    route: Route
    settings: GuidanceSettings

    def switcher(self) -> WaypointSwitcher:
        """A fresh switcher over the route with the preset's tolerance schedule."""
        n = len(self.route.waypoints) - 1
        return WaypointSwitcher(self.route.waypoints, self.scenario.start[:2],
                                tolerance_schedule(self.settings.position_tolerances_m, n),
                                tolerance_schedule(self.settings.yaw_tolerances_rad, n), self.settings.docking)


def build_mission(params: dict[str, ParamValue], source: str) -> Mission:
    """Load the scenario named by ``params['scenario']``, apply its ``guidance`` section over
    the parameters (the scenario is the file a user edits for a harbour, so it wins), load
    the vessel and plan the route.

    Raises ConfigError for bad files or values and for a route that cannot be planned
    (the message names the cause: start or berth on land, berth unreachable, ...).
    """
    scenario = load_scenario(resolve_scenario_file(str(params["scenario"])))
    merged = dict(params)
    for name, value in scenario.guidance_overrides.items():
        if name not in params:
            raise ConfigError(scenario.source, f"scenario.guidance.{name}", "unknown guidance parameter")
        merged[name] = coerce(value, params[name], scenario.source, f"scenario.guidance.{name}")
    settings = guidance_settings(merged, source)
    vessel = load_vessel(resolve_vessel_file(scenario.vessel))
    planner = planner_settings(merged, vessel.beam_m, source, vessel.length_m)
    overridden = "sample_spacing_m" in scenario.guidance_overrides or "frame_padding_m" in scenario.guidance_overrides
    check_planner_work(scenario.harbour, scenario.start, scenario.berth, planner.sample_spacing_m,
                       planner.frame_padding_m, scenario.source if overridden else source,
                       "scenario.guidance.sample_spacing_m" if overridden else "sample_spacing_m")
    try:
        route = plan_route(scenario.harbour, scenario.start, scenario.berth, planner)
    except PlanningError as exc:
        raise ConfigError(scenario.source, "scenario", str(exc)) from None
    return Mission(scenario, vessel, route, settings)
