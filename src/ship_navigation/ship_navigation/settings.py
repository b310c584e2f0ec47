"""Navigation parameters (config/ship_gnc.yaml, section ``navigation``) in SI."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ship_gnc_common import frames
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.param_checks import ParamChecks
from ship_gnc_common.stack_config import ParamValue
from ship_gnc_model.vessel import MISMATCH_SCALE_RANGE
from ship_navigation.estimator import EstimatorSettings

REFERENCE_MODES = ("topic", "fixed")
REFERENCE_MATCH = ("exact", "latest")


@dataclass(frozen=True)
class NavigationSettings:
    """Everything the navigation node needs."""

    vessel: str
    map_frame: str
    base_frame: str
    diagnostics_period_s: float
    log_throttle_s: float
    reference_mode: str
    reference_match: str
    fixed_reference_ned: np.ndarray
    estimator_enabled: bool
    estimator: EstimatorSettings


def navigation_settings(p: dict[str, ParamValue], source: str) -> NavigationSettings:
    """Validate flat parameters; errors name the parameter."""
    try:
        return _settings(p, source)
    except KeyError as exc:
        raise ConfigError(source, str(exc.args[0]), "missing parameter") from None


def _settings(p: dict[str, ParamValue], source: str) -> NavigationSettings:
    positive = ParamChecks(p, source).positive

    if p["reference.mode"] not in REFERENCE_MODES:
        raise ConfigError(source, "reference.mode", f"must be one of {REFERENCE_MODES}")
    if p["reference.match"] not in REFERENCE_MATCH:
        raise ConfigError(source, "reference.match", f"must be one of {REFERENCE_MATCH}")
    for name in ("reference.x_east_m", "reference.y_north_m", "reference.yaw_enu_deg"):
        if not math.isfinite(float(p[name])):
            raise ConfigError(source, name, "must be finite")
    deg = math.radians
    e = "estimator."
    lo, hi = MISMATCH_SCALE_RANGE
    for name in ("model_damping_scale", "model_added_mass_scale"):
        value = float(p[e + name])
        if not (math.isfinite(value) and lo <= value <= hi):
            raise ConfigError(source, e + name, f"{value!r} is outside the accepted range [{lo:g}, {hi:g}]")
    est = EstimatorSettings(
        integration_dt_s=positive(e + "integration_dt_s"),
        position_sigma_m=positive(e + "position_sigma_m"),
        heading_sigma_rad=deg(positive(e + "heading_sigma_deg")),
        velocity_sigma_mps=positive(e + "velocity_sigma_mps"),
        yaw_rate_sigma_radps=deg(positive(e + "yaw_rate_sigma_degps")),
        acceleration_sigma_mps2=positive(e + "acceleration_sigma_mps2"),
        yaw_acceleration_sigma_radps2=deg(positive(e + "yaw_acceleration_sigma_degps2")),
        bias_force_sigma=positive(e + "bias_force_sigma_n_per_sqrt_s"),
        bias_moment_sigma=positive(e + "bias_moment_sigma_nm_per_sqrt_s"),
        initial_bias_sigma_n=positive(e + "initial_bias_sigma_n"),
        initial_bias_moment_sigma_nm=positive(e + "initial_bias_moment_sigma_nm"),
        current_sigma=positive(e + "current_sigma_mps_per_sqrt_s"),
        initial_current_sigma_mps=positive(e + "initial_current_sigma_mps"),
        model_damping_scale=float(p[e + "model_damping_scale"]),
        model_added_mass_scale=float(p[e + "model_added_mass_scale"]),
        innovation_gate_sigma=float(p[e + "innovation_gate_sigma"]),
        gate_restart_steps=int(p[e + "gate_restart_steps"]),
    )
    return NavigationSettings(
        vessel=str(p["vessel"]), map_frame=str(p["map_frame"]), base_frame=str(p["base_frame"]),
        diagnostics_period_s=positive("diagnostics_period_s"), log_throttle_s=float(p["log_throttle_s"]),
        reference_mode=str(p["reference.mode"]), reference_match=str(p["reference.match"]),
        fixed_reference_ned=frames.pose_enu_to_ned(float(p["reference.x_east_m"]), float(p["reference.y_north_m"]),
                                                   deg(float(p["reference.yaw_enu_deg"]))),
        estimator_enabled=bool(p["estimator.enabled"]), estimator=est)
