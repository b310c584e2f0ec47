"""Guidance parameters (config/ship_gnc.yaml, section ``guidance``) in SI."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ship_gnc_common.errors import ConfigError
from ship_gnc_common.param_checks import ParamChecks
from ship_gnc_common.param_specs import MAX_HORIZON_STEPS
from ship_gnc_common.stack_config import ParamValue
from ship_guidance.berthing import MANOEUVRES, BerthingSettings
from ship_guidance.reference_trajectory import TrajectorySettings
from ship_guidance.speed_schedule import LateralLeg, SpeedScheduleSettings
from ship_guidance.switcher import DockingCriterion
from ship_guidance.voronoi_planner import APPROACH_MODES, PlannerSettings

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
    speed: SpeedScheduleSettings = SpeedScheduleSettings()
    reference_lead_s: float = 30.0
    time_limit_factor: float = 2.0  # config/ship_gnc.yaml gives the default and why
    line_up_position_tolerance_m: float = 5.0
    line_up_yaw_tolerance_rad: float = math.radians(3.0)
    trajectory: TrajectorySettings = TrajectorySettings()  # guidance/reference_path
    berthing: BerthingSettings = BerthingSettings()
    passage_min_width_beams: float = 2.0  # a route through a narrower passage is re-planned round it or refused

    @property
    def lateral_leg(self) -> LateralLeg:
        """The speed schedule's rules for an alongside manoeuvre's sideways leg."""
        b = self.berthing
        return LateralLeg(b.stop_mps, b.lateral_mps, b.lateral_final_mps, b.lateral_final_distance_m)


def planner_settings(p: dict[str, ParamValue], beam_m: float, source: str, length_m: float = 0.0) -> PlannerSettings:
    """Planner settings for a ship of ``beam_m`` and ``length_m``; errors name the parameter."""
    checks = ParamChecks(p, source)
    non_negative, positive = checks.non_negative, checks.positive

    if p["yaw_mode"] not in YAW_MODES:
        raise ConfigError(source, "yaw_mode", f"must be one of {YAW_MODES}")
    if int(p["connect_neighbours"]) < 1:
        raise ConfigError(source, "connect_neighbours", "must be >= 1")
    if int(p["turning_candidates"]) < 0:
        raise ConfigError(source, "turning_candidates", "must be >= 0")
    if int(p["band_above_samples"]) < 0:
        raise ConfigError(source, "band_above_samples", "must be >= 0 (0: never plan in a band)")
    def share(name: str) -> float:
        value = non_negative(name)
        if value > 1.0:
            raise ConfigError(source, name, "must be within [0, 1]")
        return value

    approach = str(p["approach"])
    if approach not in APPROACH_MODES:
        raise ConfigError(source, "approach", f"must be one of {APPROACH_MODES}")
    return PlannerSettings(
        beam_m=beam_m, length_m=length_m, safety_margin_m=non_negative("safety_margin_m"),
        berth_margin_m=non_negative("berth_margin_m"),
        sample_spacing_m=positive("sample_spacing_m"), frame_padding_m=positive("frame_padding_m"),
        clearance_penalty=non_negative("clearance_penalty"), connect_neighbours=int(p["connect_neighbours"]),
        approach_distance_m=non_negative("approach_distance_m"), thin_waypoints=bool(p["thin_waypoints"]),
        yaw_mode=str(p["yaw_mode"]), approach=approach,
        entry_extension_ship_lengths=non_negative("entry_extension_ship_lengths"),
        turning_candidates=int(p["turning_candidates"]), planning_time_budget_s=positive("planning_time_budget_s"),
        thin_keep_clearance_share=share("thin_keep_clearance_share"),
        thin_clearance_cap_m=non_negative("thin_clearance_cap_m"),
        slow_zone_m=non_negative("speed.near_berth_ship_lengths") * length_m,
        band_above_samples=int(p["band_above_samples"]), band_half_width_m=positive("band_half_width_m"),
        band_coarse_spacing_m=positive("band_coarse_spacing_m"),
        simplify_above_vertices=int(p["planning_simplify_above_vertices"]),
        simplify_tolerance_m=_simplify_tolerance(checks, source))


def _simplify_tolerance(checks: ParamChecks, source: str) -> float:
    """``planning_simplify_m``: the outline adds 2-3 x this of water to the land (never
    less clearance from the true land: room, not safety), so it is bounded by a quarter of the
    smaller margin: a passage the margins fit loses at most that much room per shore."""
    value = checks.non_negative("planning_simplify_m")
    bound = 0.25 * min(checks.non_negative("safety_margin_m"), checks.non_negative("berth_margin_m"))
    if value > bound:
        raise ConfigError(source, "planning_simplify_m",
                          f"{value:g} m is more than a quarter of the smaller of safety_margin_m and berth_margin_m "
                          f"({bound:g} m): the simplified outline grows the land by 2-3 x this")
    return value


def speed_settings(checks: ParamChecks) -> SpeedScheduleSettings:
    """The speed schedule's parameters (``speed.*``); each speed > 0, the approach speeds not rising."""
    positive, non_negative = checks.positive, checks.non_negative
    out = SpeedScheduleSettings(
        cruise_mps=positive("speed.cruise_mps"), near_berth_mps=positive("speed.near_berth_mps"),
        near_berth_ship_lengths=non_negative("speed.near_berth_ship_lengths"), final_mps=positive("speed.final_mps"),
        final_distance_m=non_negative("speed.final_distance_m"), arrival_mps=positive("speed.arrival_mps"),
        arrival_distance_m=non_negative("speed.arrival_distance_m"),
        deceleration_mps2=positive("speed.deceleration_mps2"), sway_max_mps=positive("speed.sway_max_mps"),
        preview_s=non_negative("speed.preview_s"), grid_m=positive("speed.grid_m"),
        narrow_width_beams=non_negative("speed.narrow_width_beams"), narrow_mps=positive("speed.narrow_mps"),
        clearance_beams_per_mps=non_negative("passage.clearance_beams_per_mps"))
    if not out.arrival_mps <= out.final_mps <= out.near_berth_mps:
        raise ConfigError(checks.source, "speed.arrival_mps",
                          "needs arrival_mps <= final_mps <= near_berth_mps (the approach slows down)")
    return out


def berthing_settings(checks: ParamChecks) -> BerthingSettings:
    """The alongside manoeuvre's parameters (``berthing.*``), each in its range."""
    p, source = checks.p, checks.source
    manoeuvre = str(p["berthing.manoeuvre"])
    if manoeuvre not in MANOEUVRES:
        raise ConfigError(source, "berthing.manoeuvre", f"must be one of {MANOEUVRES}")

    def within(name: str, lo: float, hi: float) -> float:
        value = checks.positive(name)
        if not lo <= value <= hi:
            raise ConfigError(source, name, f"must be within [{lo:g}, {hi:g}], got {value:g}")
        return value

    out = BerthingSettings(
        manoeuvre=manoeuvre, standoff_beams=within("berthing.standoff_beams", 0.5, 5.0),
        quay_detect_beams=within("berthing.quay_detect_beams", 0.1, 5.0),
        lateral_mps=within("berthing.lateral_mps", 0.01, 0.5),
        lateral_final_mps=within("berthing.lateral_final_mps", 0.01, 0.5),
        lateral_final_distance_m=within("berthing.lateral_final_distance_m", 0.1, 200.0),
        stop_mps=within("berthing.stop_mps", 0.01, 0.5))
    if out.lateral_final_mps > out.lateral_mps:
        raise ConfigError(source, "berthing.lateral_final_mps", "must be <= berthing.lateral_mps (the ship slows "
                                                                "down toward the quay)")
    return out


# guidance/reference_path's poses per step (horizon_s / step_s): the MPC reads at most its
# horizon, MAX_HORIZON_STEPS = 500 steps; ten times that leaves room for a finer step.  1e6 s
# at 1 ms was 10^9 poses a step
MAX_REFERENCE_POSES = 10 * MAX_HORIZON_STEPS


def docking_problem(docking: DockingCriterion, length_m: float, beam_m: float) -> tuple[str, str] | None:
    """(key, why) when the docked tolerance lets a ship count as docked off its berth, else None.

    Docked means the hull lies on its berth's footprint: a centre more than half a beam from the
    berth, or a heading error that swings the bow and stern more than half a beam
    (``length / 2 * sin(error)``), lies beside the berth, not at it.  The thesis's 5 m and 5 deg
    lie well inside (ferry 180 x 28 m: 14 m and 8.9 deg; supply vessel 76.2 x 18.8 m: 9.4 m
    and 14.3 deg); a tolerance of 100 km ended a run "docked" 50 m from its berth."""
    half_beam = 0.5 * beam_m
    if docking.position_m > half_beam:
        return "docked.position_m", (f"must be <= half the beam ({half_beam:g} m): a ship further from its berth "
                                     f"is not on it, got {docking.position_m:g}")
    limit = math.degrees(math.asin(min(1.0, beam_m / length_m))) if length_m > 0.0 else 90.0
    if math.degrees(docking.heading_rad) > limit:
        return "docked.heading_deg", (f"must be <= {limit:.3g} deg (the bow swings length/2 * sin(error) <= half "
                                      f"the beam), got {math.degrees(docking.heading_rad):g}")
    return None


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
        checks = ParamChecks(p, source)
        speed = speed_settings(checks)
        trajectory = TrajectorySettings(checks.positive("trajectory.step_s"), checks.positive("trajectory.horizon_s"),
                                        checks.positive("trajectory.acceleration_mps2"),
                                        checks.non_negative("trajectory.turn_in_place_deg"),
                                        checks.positive("trajectory.turn_rate_degps"))
        if trajectory.horizon_s < trajectory.step_s:
            raise ConfigError(source, "trajectory.horizon_s", "must be >= trajectory.step_s")
        if trajectory.horizon_s / trajectory.step_s > MAX_REFERENCE_POSES:
            raise ConfigError(source, "trajectory.step_s", f"trajectory.horizon_s {trajectory.horizon_s:g} s / "
                              f"{trajectory.step_s:g} s is more than {MAX_REFERENCE_POSES} poses per step")
        if not checks.positive("time_limit_factor") >= 1.0:
            raise ConfigError(source, "time_limit_factor", "must be >= 1 (the limit covers the schedule's time)")
        return GuidanceSettings(scenario=str(p["scenario"]), map_frame=str(p["map_frame"]),
                                speed=speed, reference_lead_s=checks.non_negative("reference_lead_s"),
                                time_limit_factor=checks.positive("time_limit_factor"),
                                line_up_position_tolerance_m=checks.positive("line_up_position_tolerance_m"),
                                line_up_yaw_tolerance_rad=math.radians(checks.positive("line_up_yaw_tolerance_deg")),
                                berthing=berthing_settings(checks),
                                passage_min_width_beams=checks.non_negative("passage.min_width_beams"),
                                reference_mode=str(p["reference_mode"]), lookahead_m=float(p["lookahead_m"]),
                                diagnostics_period_s=float(p["diagnostics_period_s"]),
                                log_throttle_s=float(p["log_throttle_s"]), position_tolerances_m=position,
                                yaw_tolerances_rad=yaw, docking=docking, trajectory=trajectory)
    except KeyError as exc:
        raise ConfigError(source, str(exc.args[0]), "missing parameter") from None
