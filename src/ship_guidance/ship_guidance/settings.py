"""Guidance parameters (config/ship_gnc.yaml, section ``guidance``) in SI."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ship_gnc_common.errors import ConfigError
from ship_gnc_common.param_checks import ParamChecks
from ship_gnc_common.stack_config import ParamValue
from ship_guidance.switcher import DockingCriterion
from ship_guidance.voronoi_planner import PlannerSettings

PRESETS = ("cv1", "cv2", "cv3", "custom")
YAW_MODES = ("tangent", "bound")
REFERENCE_MODES = ("waypoint", "lookahead")


@dataclass(frozen=True)
class GuidanceSettings:
    """The node's settings; the planner's come with the vessel's beam."""

    scenario: str
    map_frame: str
    diagnostics_period_s: float
    log_throttle_s: float
    reference_mode: str  # waypoint (thesis) | lookahead
    lookahead_m: float
    position_tolerances_m: list[float]
    yaw_tolerances_rad: list[float]
    docking: DockingCriterion


def planner_settings(p: dict[str, ParamValue], beam_m: float, source: str, length_m: float = 0.0) -> PlannerSettings:
    """Planner settings for a ship of ``beam_m`` and ``length_m``; errors name the parameter."""
    checks = ParamChecks(p, source)
    non_negative, positive = checks.non_negative, checks.positive

    if p["yaw_mode"] not in YAW_MODES:
        raise ConfigError(source, "yaw_mode", f"must be one of {YAW_MODES}")
    if int(p["connect_neighbours"]) < 1:
        raise ConfigError(source, "connect_neighbours", "must be >= 1")
    return PlannerSettings(
        beam_m=beam_m, length_m=length_m, safety_margin_m=non_negative("safety_margin_m"),
        berth_margin_m=non_negative("berth_margin_m"),
        sample_spacing_m=positive("sample_spacing_m"), frame_padding_m=positive("frame_padding_m"),
        clearance_penalty=non_negative("clearance_penalty"), connect_neighbours=int(p["connect_neighbours"]),
        approach_distance_m=non_negative("approach_distance_m"),
        narrow_passage_clearance_m=non_negative("narrow_passage_clearance_m"),
        alignment_distance_m=positive("alignment_distance_m"), thin_waypoints=bool(p["thin_waypoints"]),
        yaw_mode=str(p["yaw_mode"]))


def guidance_settings(p: dict[str, ParamValue], source: str) -> GuidanceSettings:
    """Validate the node-level parameters."""
    try:
        preset = str(p["tolerance_preset"])
        if preset not in PRESETS:
            raise ConfigError(source, "tolerance_preset", f"must be one of {PRESETS}")
        position = [float(v) for v in p[f"tolerance.{preset}_position_m"]]
        yaw = [math.radians(float(v)) for v in p[f"tolerance.{preset}_yaw_deg"]]
        if not position or not yaw or min(position) <= 0.0 or min(yaw) <= 0.0:
            raise ConfigError(source, f"tolerance.{preset}_position_m", "tolerances must be > 0")
        docking = DockingCriterion(float(p["docked.position_m"]), math.radians(float(p["docked.heading_deg"])),
                                   float(p["docked.speed_mps"]), float(p["docked.hold_s"]))
        if min(docking.position_m, docking.heading_rad, docking.speed_mps) <= 0.0 or docking.hold_s < 0.0:
            raise ConfigError(source, "docked", "position, heading and speed must be > 0, hold_s >= 0")
        if p["reference_mode"] not in REFERENCE_MODES:
            raise ConfigError(source, "reference_mode", f"must be one of {REFERENCE_MODES}")
        if not float(p["lookahead_m"]) >= 0.0:
            raise ConfigError(source, "lookahead_m", "must be >= 0")
        return GuidanceSettings(scenario=str(p["scenario"]), map_frame=str(p["map_frame"]),
                                reference_mode=str(p["reference_mode"]), lookahead_m=float(p["lookahead_m"]),
                                diagnostics_period_s=float(p["diagnostics_period_s"]),
                                log_throttle_s=float(p["log_throttle_s"]), position_tolerances_m=position,
                                yaw_tolerances_rad=yaw, docking=docking)
    except KeyError as exc:
        raise ConfigError(source, str(exc.args[0]), "missing parameter") from None
