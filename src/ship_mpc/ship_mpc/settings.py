"""MPC parameters (config/ship_gnc.yaml, section ``mpc``) to :class:`MpcSettings`, in SI."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

import numpy as np

from ship_gnc_common.errors import ConfigError
from ship_gnc_common.param_specs import DISCOVERY_WAIT_MAX_S, MAX_HORIZON_STEPS
from ship_gnc_common.stack_config import ParamValue
from ship_gnc_model.hull import HullShape
from ship_gnc_model.vessel import Vessel, scaled_vessel
from ship_mpc.controller import MpcController, MpcSettings, validate
from ship_mpc.thrust_authority import ThrustAuthority

PRESETS = ("scaled", "thesis")
SOLVERS = ("daqp", "osqp")


@dataclass(frozen=True)
class MpcNodeSettings:
    """The node's own settings beside the controller's."""

    vessel: str
    state_max_age_s: float
    map_frame: str
    base_frame: str
    diagnostics_period_s: float
    log_throttle_s: float
    busy_poll_s: float  # poll window after each command (0: block as usual)
    guidance_discovery_wait_s: float  # lockstep, trajectory: the first state waits this long for guidance's path
    executor_cpu_core: int  # core owned by the control thread (-1: none)


def horizon_steps(p: dict[str, ParamValue]) -> int:
    """N, raised so that N Ts covers ``min_horizon_s``."""
    ts = float(p["sample_time_s"])
    n = int(p["horizon_steps"])
    if ts > 0.0 and float(p["min_horizon_s"]) > 0.0:
        n = max(n, math.ceil(float(p["min_horizon_s"]) / ts - 1e-9))
    return n


def mpc_settings(p: dict[str, ParamValue], vessel: Vessel, source: str) -> MpcSettings:
    """Build and validate the controller settings; errors name the parameter."""
    try:
        return _mpc_settings(p, vessel, source)
    except KeyError as exc:
        raise ConfigError(source, str(exc.args[0]), "missing parameter") from None


def _mpc_settings(p: dict[str, ParamValue], vessel: Vessel, source: str) -> MpcSettings:
    ts = float(p["sample_time_s"])
    if not ts > 0.0:
        raise ConfigError(source, "sample_time_s", f"Ts must be > 0, got {ts}")
    if p["weights_preset"] not in PRESETS:
        raise ConfigError(source, "weights_preset", f"must be one of {PRESETS}")
    if p["solver"] not in SOLVERS:
        raise ConfigError(source, "solver", f"must be one of {SOLVERS}")
    rate = np.asarray(p["input_rate_max_per_s"], dtype=float)
    if rate.shape != (3,) or np.any(~np.isfinite(rate)) or np.any(rate <= 0.0):
        raise ConfigError(source, "input_rate_max_per_s", "needs 3 finite rates > 0 (min < max)")
    du_max = rate * ts
    lo, hi = thrust_bounds(vessel)
    bound = 0.5 * (hi - lo)
    deg = math.radians(1.0)
    formulation = str(p["formulation"])
    if formulation == "plain":
        q_output = np.asarray(p["plain.q_state"], dtype=float)
        q_input = np.asarray(p["plain.q_input"], dtype=float)
        settings = dict(output_set="pose", q_output=q_output, q_terminal=np.zeros(6), q_delta=np.zeros(9),
                        q_input=q_input, slack_quadratic=0.0, slack_linear=0.0)
    elif p["weights_preset"] == "thesis":
        q_terminal = np.asarray(p["thesis.q_terminal"], dtype=float)
        settings = dict(output_set="full", q_output=float(p["thesis.stage_factor"]) * q_terminal,
                        q_terminal=q_terminal, q_delta=np.zeros(9),
                        q_input=np.asarray(p["thesis.q_input_rate"], dtype=float),
                        slack_quadratic=float(p["thesis.slack"]), slack_linear=0.0)
    else:
        w = {k: float(p[f"scaled.{k}"]) for k in (
            "position_per_m", "heading_per_deg", "speed_per_mps", "yaw_rate_per_degps",
            "thrust_change_per_bound", "input_rate_per_bound", "slack_quadratic", "slack_linear")}
        q_delta = np.concatenate([
            [w["speed_per_mps"] / ts**2, w["speed_per_mps"] / ts**2, w["yaw_rate_per_degps"] / (deg * ts) ** 2],
            np.zeros(3), w["thrust_change_per_bound"] / bound**2])
        settings = dict(output_set="pose",
                        q_output=np.array([w["position_per_m"], w["position_per_m"], w["heading_per_deg"] / deg**2]),
                        q_terminal=np.zeros(3), q_delta=q_delta, q_input=w["input_rate_per_bound"] / du_max**2,
                        slack_quadratic=w["slack_quadratic"], slack_linear=w["slack_linear"])
    solver_settings = {k: float(p[k]) for k in ("osqp.eps_abs", "osqp.eps_rel", "osqp.max_iter",
                                                  "osqp.adaptive_rho_interval", "daqp.iter_limit", "daqp.primal_tol")}
    solver_settings["osqp.polish"] = float(bool(p["osqp.polish"]))
    # The thesis's presets come with their own terminal weight (Q_f; zero for the plain form).
    terminal = "weight" if formulation == "plain" or p["weights_preset"] == "thesis" else str(p["terminal_cost"])
    rows = constraint_settings(p, vessel) if formulation == "integral_action" else {}
    # a slack counts as a violation above the solver's own accuracy (DAQP is exact; OSQP's
    # slacks come back at its tolerance, which must not trigger the exact-penalty re-solve)
    rows["slack_tolerance"] = 1e-9 if p["solver"] == "daqp" else 100.0 * float(p["osqp.eps_abs"])
    # the turning prediction turns the velocity form's pose rows; like the rows above, integral action only
    rows["prediction"] = str(p["prediction"]) if formulation == "integral_action" else "parallel"
    rows["reference_mode"] = str(p["reference_mode"]) if formulation == "integral_action" else "setpoint"
    rows["rti_max_iterations"] = int(p["rti.max_iterations"])
    rows["rti_heading_tolerance_rad"] = math.radians(float(p["rti.heading_tolerance_deg"]))
    rows["rti_speed_tolerance_mps"] = float(p["rti.speed_tolerance_mps"])
    rows["model_damping_scale"] = float(p["model_damping_scale"])
    rows["model_added_mass_scale"] = float(p["model_added_mass_scale"])
    rows["increment_gains"] = tuple(float(p[f"increment_observer.{k}_gain"]) for k in ("pose", "velocity", "thrust"))
    n_steps = horizon_steps(p)
    if n_steps > MAX_HORIZON_STEPS:  # the QP grows as N^2: refused at the check, not a MemoryError at start-up
        raise ConfigError(source, "min_horizon_s" if int(p["horizon_steps"]) <= MAX_HORIZON_STEPS else "horizon_steps",
                          f"the horizon would be {n_steps} steps (horizon_steps {p['horizon_steps']}, raised to "
                          f"cover min_horizon_s {p['min_horizon_s']} s at sample_time_s {ts:g} s); at most "
                          f"{MAX_HORIZON_STEPS} (the condensed QP grows as N^2)")
    iter_limit = int(p["daqp.iter_limit"])
    if p["solver"] == "daqp" and iter_limit < 3 * n_steps:
        # an active-set solver adds or drops one constraint per iteration: an optimum with every
        # input at a bound (full thrust over the horizon) takes 3 N iterations from a cold start
        raise ConfigError(source, "daqp.iter_limit", f"must be >= 3 x the horizon's {n_steps} steps = {3 * n_steps} "
                          f"(one iteration per active constraint; an optimum may hold every input at a bound), "
                          f"got {iter_limit}")
    result = MpcSettings(formulation=formulation, sample_time_s=ts, horizon_steps=n_steps,
                         terminal_cost=terminal, u_min=lo, u_max=hi, du_max=du_max,
                         solver=str(p["solver"]), solver_settings=solver_settings,
                         max_failures=int(p["max_consecutive_failures"]), **settings, **rows)
    key_of = {"speed_slack": "constraints.speed slack weights", "obstacle_slack": "constraints.obstacle slack weights",
              "obstacle_rows_per_step": "constraints.obstacle.rows_per_step",
              "obstacle_margin_m": "constraints.obstacle.margin_m",
              "q_output": "scaled/thesis/plain weights", "q_terminal": "thesis.q_terminal",
              "q_input": "scaled.input_rate_per_bound / thesis.q_input_rate / plain.q_input",
              "q_delta": "scaled weights", "du_max": "input_rate_max_per_s", "u_min": "vessel thrusters",
              "max_failures": "max_consecutive_failures", "rti_max_iterations": "rti.max_iterations",
              "rti_heading_tolerance_rad": "rti.heading_tolerance_deg",
              "rti_speed_tolerance_mps": "rti.speed_tolerance_mps", "horizon_steps": "horizon_steps",
              "increment_gains": "increment_observer.pose_gain/velocity_gain/thrust_gain"}
    for name, message in validate(result):
        raise ConfigError(source, key_of.get(name, name), message)
    return result


# the keys that shape the controller's matrices (weights, rates, horizon): a failure to build
# it is named by the first of these a scenario set, else by all of them
CONTROLLER_KEYS = ("scaled.", "thesis.", "plain.", "input_rate_max_per_s", "horizon_steps", "min_horizon_s",
                   "terminal_cost", "formulation", "model_damping_scale", "model_added_mass_scale")


def built_controller(vessel: Vessel, settings: MpcSettings, source: str, key: str) -> MpcController:
    """The controller, or a ConfigError naming ``key`` when its matrices cannot be built (the
    terminal cost's Riccati equation without a finite solution: zero pose weights, or input
    rates of 1e-9 N/s, were a numpy traceback at the MPC's start-up)."""
    try:
        return MpcController(vessel, settings)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        raise ConfigError(source, key, f"the MPC cannot be built with these values: {exc}") from None


def thrust_bounds(vessel: Vessel) -> tuple[np.ndarray, np.ndarray]:
    """(min, max) thrust per DOF; surge astern limited by ``thrusters.astern_max_force_n``
    (contract 7: the vessel loader gives it, in (0, -min surge], defaulting to -min surge)."""
    lo = np.array(vessel.thrusters.min_force, dtype=float)
    hi = np.array(vessel.thrusters.max_force, dtype=float)
    lo[0] = max(lo[0], -vessel.thrusters.astern_max_force_n)
    return lo, hi


def thrust_authority(p: dict[str, ParamValue], vessel: Vessel, settings: MpcSettings) -> ThrustAuthority:
    """The thrust-need estimator (``thrust_need.*``) for the controller's bounds and Ts."""
    if str(p["thrust_need.model"]) not in ("current", "force"):
        raise ConfigError("mpc parameters", "thrust_need.model", "must be 'current' or 'force'")
    tc = float(p["thrust_need.filter_time_constant_s"])
    if not (math.isfinite(tc) and tc >= 0.0):
        raise ConfigError("mpc parameters", "thrust_need.filter_time_constant_s", f"must be >= 0, got {tc}")
    # the MPC's model of the ship (model_*_scale): the need at the berth is its balance, like its prediction
    vessel = scaled_vessel(vessel, settings.model_damping_scale, settings.model_added_mass_scale)
    return ThrustAuthority(vessel, settings.u_min, settings.u_max, settings.sample_time_s, tc,
                           math.radians(float(p["thrust_need.steady_yaw_rate_degps"])),
                           float(p["thrust_need.steady_accel_mps2"]), int(p["thrust_need.min_samples"]),
                           math.ceil(float(p["thrust_need.saturated_s"]) / settings.sample_time_s - 1e-9),
                           str(p["thrust_need.model"]),
                           (float(p["thrust_need.saturated_moving_mps"]),
                            math.radians(float(p["thrust_need.saturated_turning_degps"]))),
                           float(p["thrust_need.saturated_max_speed_mps"]),
                           math.radians(float(p["thrust_need.saturated_max_heading_offset_deg"])))


def constraint_settings(p: dict[str, ParamValue], vessel: Vessel) -> dict[str, object]:
    """The speed and obstacle rows' settings (``constraints.*``) as MpcSettings fields."""
    rows = int(p["constraints.obstacle.rows_per_step"]) if bool(p["constraints.obstacle.enabled"]) else 0
    return dict(speed_rows=bool(p["constraints.speed.enabled"]),
                speed_slack=(float(p["constraints.speed.slack_quadratic_per_mps2"]),
                             float(p["constraints.speed.slack_linear_per_mps"])),
                obstacle_rows_per_step=rows,
                obstacle_slack=(float(p["constraints.obstacle.slack_quadratic_per_m2"]),
                                float(p["constraints.obstacle.slack_linear_per_m"])),
                obstacle_margin_m=float(p["constraints.obstacle.margin_m"]),
                obstacle_margin_per_mps=float(p["constraints.obstacle.margin_per_mps"]),
                obstacle_margin_max_m=float(p["constraints.obstacle.margin_max_m"]),
                obstacle_steps=int(p["constraints.obstacle.horizon_steps"]),
                hull_points_body=HullShape(vessel.length_m, vessel.beam_m).outline_frd,
                corridor_hull_tolerance_m=float(p["constraints.corridor_hull_tolerance_m"]),
                corridor_hull_tolerance_beams=float(p["constraints.corridor_hull_tolerance_beams"]))


def node_settings(p: dict[str, ParamValue], source: str) -> MpcNodeSettings:
    """The node-level settings (frames, timing)."""
    if str(p["constraints.match"]) not in ("exact", "latest"):
        raise ConfigError(source, "constraints.match", "must be 'exact' or 'latest'")
    for name in ("state_max_age_s", "diagnostics_period_s"):
        if not float(p[name]) > 0.0:
            raise ConfigError(source, name, "must be > 0")
    if not float(p["busy_poll_s"]) >= 0.0:
        raise ConfigError(source, "busy_poll_s", "must be >= 0 (0: no busy polling)")
    if not 0.0 <= float(p["guidance_discovery_wait_s"]) <= DISCOVERY_WAIT_MAX_S:
        raise ConfigError(source, "guidance_discovery_wait_s",
                          f"must be in [0, {DISCOVERY_WAIT_MAX_S:g}] s (0: no wait)")
    if str(p["solver"]) == "osqp" and bool(p["constraints.obstacle.enabled"]) \
            and str(p["formulation"]) == "integral_action":
        # the node gets a corridor every step: a solver that does not solve those rows is refused
        raise ConfigError(source, "solver", "osqp with constraints.obstacle.enabled: OSQP does not converge on "
                                            "the corridor rows (bench/mpc_step.py: its iteration limit, first move "
                                            "off by the whole rate bound); use daqp, or disable the obstacle rows")
    core, cores = int(p["executor_cpu_core"]), os.cpu_count() or 1
    if not -1 <= core < cores:
        raise ConfigError(source, "executor_cpu_core", f"must be -1 (no pinning) or a core 0..{cores - 1}, got {core}")
    return MpcNodeSettings(vessel=str(p["vessel"]), state_max_age_s=float(p["state_max_age_s"]),
                           map_frame=str(p["map_frame"]), base_frame=str(p["base_frame"]),
                           diagnostics_period_s=float(p["diagnostics_period_s"]),
                           log_throttle_s=float(p["log_throttle_s"]), busy_poll_s=float(p["busy_poll_s"]),
                           guidance_discovery_wait_s=float(p["guidance_discovery_wait_s"]),
                           executor_cpu_core=int(p["executor_cpu_core"]))
