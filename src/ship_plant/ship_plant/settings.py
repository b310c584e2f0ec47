"""Plant node settings: validated once from flat parameters into frozen dataclasses."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ship_gnc_common import frames
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.param_checks import ParamChecks
from ship_gnc_common.schemas import check_plant_ranges
from ship_gnc_common.stack_config import ParamValue
from ship_gnc_model.dynamics import ModelOptions
from ship_plant.disturbances import DisturbanceSettings, NoiseSettings

CLOCK_MODES = ("lockstep", "realtime")


@dataclass(frozen=True)
class PlantSettings:
    """Everything the plant node needs besides the vessel, in SI and NED."""

    vessel: str
    clock_mode: str
    step_period_s: float
    integration_dt_s: float
    real_time_factor: float
    lockstep_wait_timeout_s: float
    lockstep_republish_period_s: float
    lockstep_wait_for_commander: bool
    lockstep_wait_for_subscribers: tuple[tuple[str, int], ...]  # (topic, subscriber count)
    command_timeout_s: float
    command_max_age_s: float
    diagnostics_period_s: float
    log_throttle_s: float
    map_frame: str
    base_frame: str
    seed: int
    start_eta: np.ndarray  # [N, E, psi]
    model: ModelOptions
    disturbances: DisturbanceSettings
    noise: NoiseSettings


def plant_settings(p: dict[str, ParamValue], source: str) -> PlantSettings:
    """Validate flat parameters ``p`` (names as in config/ship_gnc.yaml).

    A parameter missing from ``p`` (a stack file without it) is a :class:`ConfigError`.
    """
    try:
        settings = _plant_settings(p, source)
        check_plant_ranges(p, source)  # disturbances and seed: the physical ranges a scenario has
        return settings
    except KeyError as exc:
        raise ConfigError(source, str(exc.args[0]), "missing parameter") from None


def _plant_settings(p: dict[str, ParamValue], source: str) -> PlantSettings:
    checks = ParamChecks(p, source)
    positive, non_negative, finite = checks.positive, checks.non_negative, checks.finite

    if p["clock_mode"] not in CLOCK_MODES:
        raise ConfigError(source, "clock_mode", f"must be one of {CLOCK_MODES}, got {p['clock_mode']!r}")
    step, dt = positive("step_period_s"), positive("integration_dt_s")
    if dt > step:
        raise ConfigError(source, "integration_dt_s", f"must not exceed step_period_s ({step} s)")
    ratio = step / dt
    if abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise ConfigError(source, "integration_dt_s", f"step_period_s ({step} s) must be a whole multiple of it")
    for name in ("map_frame", "base_frame", "vessel"):
        if not str(p[name]).strip():
            raise ConfigError(source, name, "must not be empty")
    deg = math.radians
    return PlantSettings(
        vessel=str(p["vessel"]),
        clock_mode=str(p["clock_mode"]),
        step_period_s=step,
        integration_dt_s=dt,
        real_time_factor=positive("real_time_factor"),
        lockstep_wait_timeout_s=positive("lockstep_wait_timeout_s"),
        lockstep_republish_period_s=positive("lockstep_republish_period_s"),
        lockstep_wait_for_commander=bool(p["lockstep_wait_for_commander"]),
        lockstep_wait_for_subscribers=_topic_counts(str(p["lockstep_wait_for_subscribers"]), source),
        command_timeout_s=positive("command_timeout_s"),
        command_max_age_s=positive("command_max_age_s"),
        diagnostics_period_s=positive("diagnostics_period_s"),
        log_throttle_s=non_negative("log_throttle_s"),
        map_frame=str(p["map_frame"]),
        base_frame=str(p["base_frame"]),
        seed=int(p["seed"]),
        start_eta=frames.pose_enu_to_ned(
            finite("start_pose.x_east_m"), finite("start_pose.y_north_m"),
            deg(finite("start_pose.yaw_enu_deg"))),
        model=ModelOptions(
            coriolis=bool(p["model.coriolis"]),
            quadratic_damping=bool(p["model.quadratic_damping"]),
            thruster_rate_limit=bool(p["model.thruster_rate_limit"]),
        ),
        disturbances=DisturbanceSettings(
            current_speed_mps=non_negative("current.speed_mps"),
            current_set_toward_rad=deg(finite("current.set_toward_deg")),
            current_variation_sigma_mps=non_negative("current.variation_sigma_mps"),
            current_variation_time_constant_s=positive("current.variation_time_constant_s"),
            wind_speed_mps=non_negative("wind.speed_mps"),
            wind_from_rad=deg(finite("wind.from_deg")),
            air_density_kg_m3=positive("wind.air_density_kg_m3"),
            bias_ned=np.array([finite("bias.force_north_n"), finite("bias.force_east_n"),
                               finite("bias.moment_down_nm")]),
        ),
        noise=NoiseSettings(
            enabled=bool(p["noise.enabled"]),
            position_sigma_m=non_negative("noise.position_sigma_m"),
            heading_sigma_rad=deg(non_negative("noise.heading_sigma_deg")),
            velocity_sigma_mps=non_negative("noise.velocity_sigma_mps"),
            yaw_rate_sigma_radps=deg(non_negative("noise.yaw_rate_sigma_degps")),
        ),
    )


def _topic_counts(text: str, source: str) -> tuple[tuple[str, int], ...]:
    """``"a, b:2"`` -> ``(("a", 1), ("b", 2))``: topics and how many subscribers to wait for."""
    out = []
    for item in (t.strip() for t in text.split(",")):
        if not item:
            continue
        topic, _, count = item.partition(":")
        try:
            n = int(count) if count else 1
        except ValueError:
            raise ConfigError(source, "lockstep_wait_for_subscribers", f"bad count in {item!r}") from None
        if n < 1:
            raise ConfigError(source, "lockstep_wait_for_subscribers", f"count must be >= 1 in {item!r}")
        out.append((topic.strip(), n))
    return tuple(out)
