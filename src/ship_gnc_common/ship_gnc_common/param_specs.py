"""What every stack parameter is: type, unit, range, live or read once, meaning (no rclpy).

One table keyed by node section (``config/ship_gnc.yaml``'s keys); a test checks that the
file and the table name the same parameters.  ``ros_params`` turns a spec into a typed
``ParameterDescriptor`` (``ros2 param describe`` shows unit, range and whether a set takes
effect) and refuses values outside it, at start-up and on a set.  A *live* parameter is
applied by its node at its next step; every other one is read once at start-up and
declared ``read_only``, so ``ros2 param set`` on it fails with the reason instead of
reporting a success that changes nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from ship_gnc_common.errors import ConfigError

KINDS = ("bool", "int", "float", "str", "float[]")
ROS_OWNED = frozenset({"use_sim_time"})  # declared by rclpy itself, with its own descriptor
INT64 = (-(2**63), 2**63 - 1)


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: ``kind`` (see KINDS), SI ``unit`` ('' when none), inclusive range
    ``low``..``high`` (per element for arrays; None: unbounded), ``above``: an exclusive
    lower bound instead, ``choices`` for enumerated strings, ``live``: applied at the next
    step when set at run time."""

    kind: str
    unit: str
    text: str
    low: float | None = None
    high: float | None = None
    above: float | None = None
    choices: tuple[str, ...] = ()
    live: bool = False

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ValueError(f"unknown parameter kind {self.kind!r}")
        if self.low is not None and self.above is not None:
            raise ValueError("give low or above, not both")

    def problem(self, value: object) -> str | None:
        """Why ``value`` is not acceptable, or None (type, finiteness, range, choices)."""
        if self.kind == "bool":
            return None if isinstance(value, bool) else f"expected a bool, got {value!r}"
        if self.kind == "str":
            if not isinstance(value, str):
                return f"expected a string, got {value!r}"
            if self.choices and value not in self.choices:
                return f"must be one of {list(self.choices)}, got {value!r}"
            return None
        if self.kind == "float[]":
            if not isinstance(value, (list, tuple)) or not all(_is_number(v) for v in value):
                return f"expected a list of numbers, got {value!r}"
            for i, v in enumerate(value):
                why = self._number_problem(float(v))
                if why:
                    return f"element {i}: {why}"
            return None
        if self.kind == "int" and not (isinstance(value, int) and not isinstance(value, bool)):
            return f"expected an integer, got {value!r}"
        if self.kind == "float" and not _is_number(value):
            return f"expected a number, got {value!r}"
        return self._number_problem(value)

    def _number_problem(self, value: float) -> str | None:
        if not finite_number(value):
            return f"must be finite and within the float range, got {str(value)[:40]}"
        if self.above is not None and not value > self.above:
            return f"must be > {self.above:g}{self._unit()}, got {value:g}"
        if self.low is not None and value < self.low:
            return f"must be >= {self.low:g}{self._unit()}, got {value:g}"
        if self.high is not None and value > self.high:
            return f"must be <= {self.high:g}{self._unit()}, got {value:g}"
        return None

    def _unit(self) -> str:
        return f" {self.unit}" if self.unit else ""

    def range_text(self) -> str:
        """The accepted values in words (for the descriptor's additional_constraints)."""
        parts = []
        if self.choices:
            parts.append("one of " + ", ".join(self.choices))
        if self.above is not None:
            parts.append(f"> {self.above:g}")
        if self.low is not None:
            parts.append(f">= {self.low:g}")
        if self.high is not None:
            parts.append(f"<= {self.high:g}")
        if self.kind in ("int", "float", "float[]"):
            parts.append("finite")
        where = " (each element)" if self.kind == "float[]" else ""
        return (", ".join(parts) + where) if parts else ""

    def description(self) -> str:
        """Meaning, unit and when a change takes effect, as ``ros2 param describe`` shows it."""
        unit = f" [{self.unit}]" if self.unit else ""
        when = "live: a set is checked and applied at the node's next step" if self.live else \
            "read once at start-up (read-only)"
        return f"{self.text}{unit}; {when}"


def finite_number(value: object) -> bool:
    """A number (no bool) that is finite as a float: an integer beyond the float range (a YAML
    integer of 400 digits) is not, and is refused instead of raising OverflowError."""
    if not _is_number(value):
        return False
    try:
        return math.isfinite(float(value))
    except OverflowError:
        return False


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _f(unit: str, text: str, low: float | None = None, high: float | None = None, *, above: float | None = None,
       live: bool = False) -> ParamSpec:
    return ParamSpec("float", unit, text, low, high, above, live=live)


def _pos(unit: str, text: str, high: float | None = None, *, live: bool = False) -> ParamSpec:
    return ParamSpec("float", unit, text, None, high, 0.0, live=live)


def _nonneg(unit: str, text: str, high: float | None = None, *, live: bool = False) -> ParamSpec:
    return ParamSpec("float", unit, text, 0.0, high, live=live)


def _i(text: str, low: int, high: int, unit: str = "") -> ParamSpec:
    return ParamSpec("int", unit, text, low, high)


def _b(text: str) -> ParamSpec:
    return ParamSpec("bool", "", text)


def _s(text: str, *choices: str) -> ParamSpec:
    return ParamSpec("str", "", text, choices=tuple(choices))


def _arr(unit: str, text: str, low: float | None = None, *, above: float | None = None,
         live: bool = False) -> ParamSpec:
    return ParamSpec("float[]", unit, text, low, None, above, live=live)


# ---- physical ceilings --------------------------------------------------------------------
# A value is bounded by physics, not by the float range (issue 18: ``scaled.slack_linear 1e308``
# was accepted and every later MPC step answered the fallback; ``lookahead_m 1e308`` too).
# Every number whose spec gives no upper bound gets its unit's ceiling below (and, when it
# has no lower bound either, minus it): far above any use, far below where the arithmetic
# breaks.  The weights' ceiling is what the QP's conditioning allows: a cost of weight 1e13
# next to one of weight 1 keeps 3 of double precision's 16 digits for the small one.
MAX_WEIGHT = 1.0e13
UNIT_CEILINGS: dict[str, float] = {
    "s": 1.0e6,  # 11.6 days, the scenario time limit's ceiling
    "m": 2.0e5,  # the map's coordinate limit (file_schemas.MAX_COORDINATE_M)
    "m/s": 50.0, "m/s^2": 10.0, "deg": 360.0, "deg/s": 90.0, "deg/s^2": 90.0, "kg/m^3": 10.0,
    "N": 1.0e9, "N*m": 1.0e12, "N/sqrt(s)": 1.0e9, "N*m/sqrt(s)": 1.0e12, "m/s/sqrt(s)": 10.0,
    "N/s, N/s, N*m/s": 1.0e12, "ship lengths": 1000.0,
    "-": MAX_WEIGHT, "1/m^2": MAX_WEIGHT, "1/deg^2": MAX_WEIGHT, "s^2/m^2": MAX_WEIGHT, "s^2/deg^2": MAX_WEIGHT,
    "SI": MAX_WEIGHT, "1/m": MAX_WEIGHT, "s/m": MAX_WEIGHT,
}
# the MPC's horizon, after min_horizon_s raised it: the condensed QP's prediction maps grow
# as N^2 (18 states x 3N inputs per step): N = 500 is ~110 MB, N = 10^6 died with MemoryError
MAX_HORIZON_STEPS = 500
# RK4 sub-steps per control step (plant integration_dt_s, navigation estimator.integration_dt_s):
# 10 s at 1 ms; estimator.integration_dt_s = 1e-7 s (10^8 sub-steps a step) hung a run for minutes
MAX_SUBSTEPS = 10_000
# the QP solvers' least useful settings (measured on South Harbour's first 1500 s, 150 steps:
# DAQP needs at most 6 iterations, median 1; OSQP median 25, 2 % of steps over 4000)
OSQP_MIN_ITER = 1000  # OSQP checks convergence every 25 iterations: below 25 no step is ever solved
SOLVER_TOLERANCE_MAX = 1e-3  # OSQP's own default eps; config uses 1e-7 (at 1e-6 the first move was 2 % off)
# guidance's speeds become guidance/speed_limit, which the MPC refuses below its floor
# (ship_mpc.mpc_step.SPEED_LIMIT_FLOOR_MPS, the same value): a schedule under it only feeds fallbacks
SPEED_FLOOR_MPS = 0.01
# a wall timer faster than 100 Hz (diagnostics, discovery, flush) only steals the control thread's core
MIN_PERIOD_S = 0.01
# the MPC's first state waits at most this long for guidance's discovery (mpc.guidance_discovery_wait_s)
DISCOVERY_WAIT_MAX_S = 120.0
# guidance.abort.confirm_steps at most: 1000 s at Ts 10 s (the need is a 120 s filter's)
CONFIRM_STEPS_MAX = 100


def _bounded(spec: ParamSpec) -> ParamSpec:
    """``spec`` with its unit's ceiling where it gives no upper bound (numbers only)."""
    if spec.kind not in ("float", "float[]") or spec.high is not None:
        return spec
    ceiling = UNIT_CEILINGS.get(spec.unit)
    if ceiling is None:
        raise ValueError(f"no physical ceiling for the unit {spec.unit!r}: add it to UNIT_CEILINGS")
    low = -ceiling if spec.low is None and spec.above is None else spec.low
    return replace(spec, low=low, high=ceiling)


_PERIOD = "wall seconds between /diagnostics messages"
_THROTTLE = "wall seconds between repeated warnings"

SPECS: dict[str, dict[str, ParamSpec]] = {
    "plant": {
        "vessel": _s("a vessel name in config/vessels/ or a path to a vessel YAML file"),
        "clock_mode": _s("lockstep: one step per command, as fast as possible; realtime: paced by the wall clock",
                         "lockstep", "realtime"),
        "step_period_s": _pos("s", "control period: one state message and one command per step (= the MPC's Ts)"),
        "integration_dt_s": _pos("s", "RK4 step; step_period_s must be a whole multiple of it"),
        "real_time_factor": _pos("-", "realtime mode: simulated seconds per wall second", 1e6, live=True),
        "lockstep_wait_timeout_s": _pos("s", "lockstep: wall seconds to wait for a step's command (time the "
                                               "plant's own process was held up does not count)"),
        "lockstep_republish_period_s": _f("s", "lockstep: wall period of re-sending an unanswered measurement",
                                          MIN_PERIOD_S),
        "lockstep_wait_for_commander": _b("lockstep: start stepping once a command publisher exists"),
        "lockstep_wait_for_subscribers": _s("lockstep: also wait for subscribers, 'topic[:count]' comma-separated"),
        "command_timeout_s": _pos("s", "simulated seconds without a valid command before zero thrust"),
        "command_max_age_s": _pos("s", "realtime: a command older than this (simulated) is stale"),
        "diagnostics_period_s": _f("s", _PERIOD, MIN_PERIOD_S),
        "log_throttle_s": _nonneg("s", _THROTTLE),
        "map_frame": _s("frame of poses (REP-105 map, ENU)"),
        "base_frame": _s("body frame of twists and wrenches (REP-103 base_link, FLU)"),
        "seed": _i("seed of the current variation and the measurement noise", 0, INT64[1]),
        "start_pose.x_east_m": _f("m", "start position east in map"),
        "start_pose.y_north_m": _f("m", "start position north in map"),
        "start_pose.yaw_enu_deg": _f("deg", "start heading, ROS yaw (counter-clockwise from east)"),
        "model.coriolis": _b("include C_RB(nu) and C_A(nu_r) (thesis 2.28)"),
        "model.quadratic_damping": _b("include quadratic damping (physical top speed)"),
        "model.thruster_rate_limit": _b("limit d(tau)/dt to the vessel's max_rate"),
        "current.speed_mps": _nonneg("m/s", "current speed"),
        "current.set_toward_deg": _f("deg", "direction the current flows toward, clockwise from north"),
        "current.variation_sigma_mps": _nonneg("m/s", "std of a Gauss-Markov current speed variation (0: constant)"),
        "current.variation_time_constant_s": _pos("s", "time constant of the current variation"),
        "wind.speed_mps": _nonneg("m/s", "wind speed"),
        "wind.from_deg": _f("deg", "direction the wind blows from, clockwise from north"),
        "wind.air_density_kg_m3": _pos("kg/m^3", "air density"),
        "bias.force_north_n": _f("N", "the thesis's constant bias b (2.30), north force"),
        "bias.force_east_n": _f("N", "the thesis's constant bias b (2.30), east force"),
        "bias.moment_down_nm": _f("N*m", "the thesis's constant bias b (2.30), yaw moment about down"),
        "noise.enabled": _b("add seeded Gaussian measurement noise"),
        "noise.position_sigma_m": _nonneg("m", "std of the position noise"),
        "noise.heading_sigma_deg": _nonneg("deg", "std of the heading noise"),
        "noise.velocity_sigma_mps": _nonneg("m/s", "std of the velocity noise"),
        "noise.yaw_rate_sigma_degps": _nonneg("deg/s", "std of the yaw-rate noise"),
    },
    "navigation": {
        "vessel": _s("a vessel name in config/vessels/ or a path (the estimator's model)"),
        "map_frame": _s("frame of the reference and odometry (map, ENU)"),
        "base_frame": _s("body frame (base_link, FLU)"),
        "diagnostics_period_s": _f("s", _PERIOD, MIN_PERIOD_S),
        "log_throttle_s": _nonneg("s", _THROTTLE),
        "stamp_future_tolerance_s": _pos("s", "an input stamped later than this past the node's clock is rejected"),
        "reference.mode": _s("topic: guidance/reference; fixed: the pose below", "topic", "fixed"),
        "reference.match": _s("exact: wait for the reference stamped t_k (lockstep); latest: the newest one",
                              "exact", "latest"),
        "reference.x_east_m": _f("m", "fixed mode: reference position east in map"),
        "reference.y_north_m": _f("m", "fixed mode: reference position north in map"),
        "reference.yaw_enu_deg": _f("deg", "fixed mode: reference heading, ROS yaw"),
        "estimator.enabled": _b("run the EKF (off: measurements pass straight through, thesis 3.1)"),
        "estimator.integration_dt_s": _pos("s", "EKF prediction sub-step"),
        "estimator.position_sigma_m": _pos("m", "position measurement noise assumed by the filter"),
        "estimator.heading_sigma_deg": _pos("deg", "heading measurement noise assumed by the filter"),
        "estimator.velocity_sigma_mps": _pos("m/s", "velocity measurement noise assumed by the filter"),
        "estimator.yaw_rate_sigma_degps": _pos("deg/s", "yaw-rate measurement noise assumed by the filter"),
        "estimator.acceleration_sigma_mps2": _pos("m/s^2", "process noise: white acceleration on u and v"),
        "estimator.yaw_acceleration_sigma_degps2": _pos("deg/s^2", "process noise: white yaw acceleration"),
        "estimator.bias_force_sigma_n_per_sqrt_s": _pos("N/sqrt(s)", "random walk of the earth-fixed bias force"),
        "estimator.bias_moment_sigma_nm_per_sqrt_s": _pos("N*m/sqrt(s)", "random walk of the bias moment"),
        "estimator.initial_bias_sigma_n": _pos("N", "initial std of the bias force"),
        "estimator.initial_bias_moment_sigma_nm": _pos("N*m", "initial std of the bias moment"),
        "estimator.current_sigma_mps_per_sqrt_s": _pos("m/s/sqrt(s)", "random walk of the earth-fixed current"),
        "estimator.initial_current_sigma_mps": _pos("m/s", "initial std of the current"),
        "estimator.model_damping_scale": _f("", "model mismatch: the filter's damping (D and d) over the vessel's",
                                            0.25, 4.0),
        "estimator.model_added_mass_scale": _f("", "model mismatch: the filter's added mass M_A over the vessel's",
                                               0.25, 4.0),
        "estimator.innovation_gate_sigma": _f("", "a measurement more than this many standard deviations "
                                              "(Mahalanobis, P + R) off the prediction is not fused", 3.0, 1.0e6),
        "estimator.gate_restart_steps": _i("gated measurements in a row after which the filter starts again "
                                           "from the measurement", 1, 1000),
    },
    "mpc": {
        "vessel": _s("a vessel name in config/vessels/ or a path (the prediction model)"),
        "formulation": _s("integral_action (thesis 4.3, model 2.37) or plain (thesis 4.2, model 2.36)",
                          "integral_action", "plain"),
        "sample_time_s": _pos("s", "Ts of the prediction model; must equal the plant's step_period_s"),
        "prediction": _s("turning: positions rotated with the planned headings, linearised about the last plan "
                         "(ship_mpc/rti_model.py); parallel: the thesis's vessel-parallel model (integral action only)",
                         "turning", "parallel"),
        "rti.max_iterations": _i("turning: QPs per step at most, each re-linearised about the plan before", 1, 10),
        "rti.heading_tolerance_deg": _pos("deg", "turning: re-linearise while the plan's headings leave its guide's "
                                                 "by more than this"),
        "rti.speed_tolerance_mps": _pos("m/s", "turning: ... or its surge or sway by more than this"),
        "model_damping_scale": _f("", "model mismatch: the MPC model's damping (D and d) over the vessel's",
                                  0.25, 4.0),
        "model_added_mass_scale": _f("", "model mismatch: the MPC model's added mass M_A over the vessel's",
                                     0.25, 4.0),
        "reference_mode": _s("trajectory: track guidance/reference_path over the horizon; setpoint: hold the "
                             "navigation state's one reference pose (the thesis)", "trajectory", "setpoint"),
        "horizon_steps": _i("prediction horizon N (raised to cover min_horizon_s, at most MAX_HORIZON_STEPS)", 1,
                            MAX_HORIZON_STEPS, "steps"),
        "min_horizon_s": _nonneg("s", "the horizon covers at least this (braking under the rate bounds)"),
        "terminal_cost": _s("riccati (DARE) or weight", "riccati", "weight"),
        "weights_preset": _s("scaled (the weights below) or thesis (raw SI, thesis 4.3 / appendix A)",
                             "scaled", "thesis"),
        "solver": _s("QP solver", "daqp", "osqp"),
        "input_rate_max_per_s": _arr("N/s, N/s, N*m/s", "hard bound on d(u)/dt per DOF (surge, sway, yaw)",
                                     above=0.0),
        "max_consecutive_failures": _i("QP failures in a row before zero thrust", 0, 1_000_000),
        "state_max_age_s": _pos("s", "a state older than this against /clock is stale"),
        "map_frame": _s("frame of the predicted path (map, ENU)"),
        "base_frame": _s("frame of the thrust command (base_link, FLU)"),
        "diagnostics_period_s": _f("s", _PERIOD, MIN_PERIOD_S),
        "log_throttle_s": _nonneg("s", _THROTTLE),
        "busy_poll_s": _nonneg("s", "after each command poll for the next state this long instead of sleeping", 10.0),
        "guidance_discovery_wait_s": _nonneg("s", "lockstep, trajectory: the first state waits this long (wall) "
                                                  "for guidance's reference path while discovery finds guidance",
                                             DISCOVERY_WAIT_MAX_S),
        "executor_cpu_core": _i("the core the control thread owns; -1: no pinning", -1, 4095),
        "stamp_future_tolerance_s": _pos("s", "an input stamped later than this past the node's clock is rejected"),
        "scaled.position_per_m": _nonneg("1/m^2", "weight of (position error / 1 m)^2", live=True),
        "scaled.heading_per_deg": _nonneg("1/deg^2", "weight of (heading error / 1 deg)^2", live=True),
        "scaled.speed_per_mps": _nonneg("s^2/m^2", "weight of (speed / 1 m/s)^2, speed from d_eta / Ts", live=True),
        "scaled.yaw_rate_per_degps": _nonneg("s^2/deg^2", "weight of (yaw rate / 1 deg/s)^2", live=True),
        "scaled.thrust_change_per_bound": _nonneg("-", "weight of (d_tau / thrust bound)^2", live=True),
        "scaled.input_rate_per_bound": _nonneg("-", "weight of (du / (input_rate_max * Ts))^2", live=True),
        "scaled.slack_quadratic": _nonneg("-", "weight of eps^2, eps = bound violation as a share", live=True),
        "scaled.slack_linear": _nonneg("-", "weight of eps (exact penalty)", live=True),
        "thesis.q_terminal": _arr("SI", "Q_f of the thesis (raw SI, 9 states)", 0.0, live=True),
        "thesis.stage_factor": _nonneg("-", "Q1 = stage_factor * Q_f", live=True),
        "thesis.q_input_rate": _arr("SI", "Q2 of the thesis (input rate weights)", 0.0, live=True),
        "thesis.slack": _nonneg("SI", "S of the thesis (slack weight)", live=True),
        "plain.q_state": _arr("SI", "Q1 on [eta, nu] of thesis 4.2", 0.0, live=True),
        "plain.q_input": _arr("SI", "input weights of thesis 4.2", 0.0, live=True),
        "osqp.eps_abs": _pos("-", "OSQP absolute tolerance", SOLVER_TOLERANCE_MAX),
        "osqp.eps_rel": _pos("-", "OSQP relative tolerance", SOLVER_TOLERANCE_MAX),
        "osqp.polish": _b("OSQP solution polishing"),
        "osqp.max_iter": _i("OSQP iteration limit (a step's solve time grows with it)", OSQP_MIN_ITER, 1_000_000),
        "osqp.adaptive_rho_interval": _i("iterations between rho updates (0: OSQP's choice)", 0, 2**31 - 1),
        "daqp.iter_limit": _i("DAQP iteration limit (a step's solve time grows with it; at least the QP's "
                               "variables, 3 N + slacks: checked with the horizon)", 1, 1_000_000),
        "daqp.primal_tol": _pos("-", "DAQP primal feasibility tolerance", SOLVER_TOLERANCE_MAX),
        "constraints.speed.enabled": _b("|surge|, |sway| <= guidance/speed_limit over the horizon (soft rows)"),
        "constraints.speed.slack_quadratic_per_mps2": _nonneg("s^2/m^2", "weight of the speed rows' slack squared"),
        "constraints.speed.slack_linear_per_mps": _nonneg("s/m", "exact-penalty weight of the speed rows' slack"),
        "constraints.obstacle.enabled": _b("hull corners inside guidance/corridor over the horizon (soft rows)"),
        "constraints.obstacle.rows_per_step": _i("corridor edges kept per predicted step (the nearest)", 0, 100),
        "constraints.obstacle.horizon_steps": _i("predicted steps with corridor rows (0: all N)", 0, MAX_HORIZON_STEPS,
                                                 "steps"),
        "constraints.obstacle.margin_m": _nonneg("m", "hull corners keep this far inside the corridor at rest"),
        "constraints.obstacle.margin_per_mps": _nonneg("s", "... plus this per m/s of the planned speed"),
        "constraints.obstacle.margin_max_m": _nonneg("m", "... up to this"),
        "constraints.obstacle.slack_quadratic_per_m2": _nonneg("1/m^2", "weight of the corridor rows' slack squared"),
        "constraints.obstacle.slack_linear_per_m": _nonneg("1/m", "exact-penalty weight of the corridor rows' slack"),
        "constraints.match": _s("exact: a state waits for its step's corridor and speed limit; latest: what is there",
                                "exact", "latest"),
        "constraints.corridor_max_age_s": _pos("s", "a corridor or speed limit older than the state by more is stale"),
        # bounded well below a corridor about another place: 100 m + 4 beams lets a ferry-sized
        # hull stand ~210 m outside, still far from the 5 km attack (issue 18) and any real corridor
        "constraints.corridor_hull_tolerance_m": _nonneg("m", "a hull corner may stand this far outside its "
                                                         "corridor (+ the beams below) before it is refused", 100.0),
        "constraints.corridor_hull_tolerance_beams": _nonneg("beams", "... plus this many beams", 4.0),
        "increment_observer.pose_gain": _f("-", "observer gain of the pose increments d_eta (1: measured, the thesis)",
                                           None, 1.0, above=0.0),
        "increment_observer.velocity_gain": _f("-", "observer gain of the velocity increments d_nu (1: measured)",
                                               None, 1.0, above=0.0),
        "increment_observer.thrust_gain": _f("-", "observer gain of the thrust increments d_tau (1: measured)",
                                             None, 1.0, above=0.0),
        "thrust_need.filter_time_constant_s": _nonneg("s", "first-order low-pass of the thrust-need estimate"),
        "thrust_need.steady_yaw_rate_degps": _nonneg("deg/s", "the estimate is updated only turning slower than this"),
        "thrust_need.steady_accel_mps2": _nonneg("m/s^2", "... and accelerating less than this"),
        "thrust_need.min_samples": _i("steady steps before a need is published (at most 100: 1000 s at Ts = 10 s, "
                                        "a fifth of South Harbour's mission; more leaves the abort check no need "
                                        "before the berth)", 0, 100),
        "thrust_need.model": _s("force: an earth-fixed disturbance force; current: an equivalent current",
                                "force", "current"),
        "thrust_need.saturated_moving_mps": _nonneg("m/s", "a DOF at its limit moving the ship its way faster than "
                                                           "this is manoeuvring: its steps do not count (surge, sway)"),
        "thrust_need.saturated_turning_degps": _nonneg("deg/s", "the same for yaw: turning the ship its way faster"),
        "thrust_need.saturated_max_speed_mps": _nonneg("m/s", "saturated steps count only while the ship is slower "
                                                              "than this over ground (under way: holding a track)"),
        "thrust_need.saturated_max_heading_offset_deg": _nonneg("deg", "... and only while its axes lie within this "
                                                                       "of the berth's, either way round", 90.0),
        "thrust_need.saturated_s": _nonneg("s", "a DOF at its thrust limit this long needs at least the limit "
                                                "(0: off)"),
    },
    "guidance": {
        "scenario": _s("a scenario name in config/scenarios/ or a path to a scenario YAML file"),
        "map_sha256": _s("the map's digest as the run checked it (HarbourMap.digest); '': not checked"),
        "map_frame": _s("frame of the route, reference and markers (map, ENU)"),
        "diagnostics_period_s": _f("s", _PERIOD, MIN_PERIOD_S),
        "log_throttle_s": _nonneg("s", _THROTTLE),
        "stamp_future_tolerance_s": _pos("s", "an input stamped later than this past the node's clock is rejected"),
        "safety_margin_m": _nonneg("m", "route clearance = half beam + this"),
        "berth_margin_m": _nonneg("m", "clearance at start, berth and on the approach leg = half beam + this"),
        "sample_spacing_m": _pos("m", "boundary sampling for the Voronoi diagram"),
        "frame_padding_m": _pos("m", "bounding frame around the scene (bounds the diagram only)"),
        "clearance_penalty": _nonneg("-", "edge cost = length * (1 + penalty * required / clearance)", 1.0e6),
        "connect_neighbours": _i("Voronoi vertices tried when linking start and approach", 1, 10_000),
        "approach_distance_m": _nonneg("m", "approach leg along the berth heading (0: none); a berth's "
                                       "approach_length_m overrides it"),
        "approach": _s("ahead, or astern (the last leg stern first); a berth's own approach overrides it",
                       "ahead", "astern"),
        "entry_extension_ship_lengths": _nonneg("ship lengths", "the berth line is extended this far behind the "
                                                "approach point for entry points needing no turn"),
        "turning_candidates": _i("open-water turning points tried when no direct route fits the hull", 0, 10_000),
        "planning_simplify_above_vertices": _i("land of more vertices is planned on its conservative outline",
                                               0, 10**7, "vertices"),
        "planning_simplify_m": _nonneg("m", "Douglas-Peucker tolerance of that outline (grown by it: contains the "
                                            "land); at most a quarter of the smaller margin", 100.0),
        "planning_time_budget_s": _pos("s", "route planning refuses, naming this, when it takes more CPU time "
                                       "of its thread (a loaded machine does not refuse more)"),
        "band_above_samples": _i("maps sampled into more boundary points than this plan the fine graph only in a "
                                 "band around a coarse route, the whole map when the band has none (0: never)",
                                 0, 1_000_000_000),
        "band_half_width_m": _pos("m", "the band: the coarse route grown by this on each side"),
        "band_coarse_spacing_m": _pos("m", "boundary sampling of the coarse route (band planning)"),
        "thin_waypoints": _b("drop waypoints the straight leg past them does not need"),
        "thin_keep_clearance_share": _f("-", "a thinned leg keeps this share of the skipped path's hull clearance",
                                        0.0, 1.0),
        "thin_clearance_cap_m": _nonneg("m", "... up to safety margin + this"),
        "yaw_mode": _s("tangent: heading along the path; bound: slope of the nearest bound (thesis)",
                       "tangent", "bound"),
        "reference_mode": _s("waypoint: the active waypoint (thesis); lookahead: a point ahead on the leg",
                             "waypoint", "lookahead"),
        "lookahead_m": _nonneg("m", "lookahead mode: distance of the reference point ahead on the leg", live=True),
        "trajectory.step_s": _pos("s", "guidance/reference_path: spacing of its poses in time (the MPC's Ts)"),
        "trajectory.horizon_s": _pos("s", "guidance/reference_path: time covered after t_k (>= the MPC's N Ts)"),
        "trajectory.turn_in_place_deg": _f("deg", "guidance/reference_path: a waypoint turning the heading more "
                                            "than this is reached at rest and turned in place", 0.0, 180.0),
        "trajectory.turn_rate_degps": _pos("deg/s", "guidance/reference_path: the yaw rate of a turn in place"),
        "trajectory.acceleration_mps2": _pos("m/s^2", "guidance/reference_path: largest gain of speed along "
                                                   "the route, from the ship's present speed"),
        "reference_lead_s": _nonneg("s", "lookahead: the reference is min(lookahead_m, speed limit * this) ahead"),
        "time_limit_factor": _f("-", "no limits.time_s in the scenario: limit = factor * (schedule time + hold)",
                                1.0, 100.0),
        "berthing.manoeuvre": _s("auto: alongside where a quay lies abeam, else along the berth line; line; "
                                 "alongside (a berth's own manoeuvre overrides it)", "auto", "line", "alongside"),
        "berthing.standoff_beams": _f("beams", "alongside: the pre-berth point's distance abeam of the berth",
                                      0.5, 5.0),
        "berthing.quay_detect_beams": _f("beams", "a quay within this of a hull side makes a berth alongside",
                                         0.1, 5.0),
        "berthing.lateral_mps": _f("m/s", "alongside: largest sideways speed closing the quay", 0.01, 0.5),
        "berthing.lateral_final_mps": _f("m/s", "alongside: ... over the last berthing.lateral_final_distance_m",
                                         0.01, 0.5),
        "berthing.lateral_final_distance_m": _f("m", "alongside: the last stretch of the sideways leg", 0.1, 200.0),
        "berthing.stop_mps": _f("m/s", "alongside: speed at the pre-berth point and surge limit sideways",
                                0.01, 0.5),
        "speed.cruise_mps": _f("m/s", "speed schedule: open water", SPEED_FLOOR_MPS),
        "speed.near_berth_mps": _f("m/s", "speed schedule: within speed.near_berth_ship_lengths of the berth",
                                   SPEED_FLOOR_MPS),
        "speed.near_berth_ship_lengths": _nonneg("ship lengths", "speed schedule: the near-berth stretch"),
        "speed.final_mps": _f("m/s", "speed schedule: in the last speed.final_distance_m", SPEED_FLOOR_MPS),
        "speed.final_distance_m": _nonneg("m", "speed schedule: the final stretch"),
        "speed.arrival_mps": _f("m/s", "speed schedule: over the last speed.arrival_distance_m", SPEED_FLOOR_MPS),
        "speed.arrival_distance_m": _nonneg("m", "speed schedule: the berthing stretch (the docking distance)"),
        "speed.deceleration_mps2": _pos("m/s^2", "the schedule is reachable braking at this"),
        "speed.sway_max_mps": _f("m/s", "largest |sway| (guidance/speed_limit twist.linear.y)", SPEED_FLOOR_MPS),
        "speed.preview_s": _nonneg("s", "guidance/speed_limit: least limit over this much sailing ahead"),
        "speed.grid_m": _pos("m", "resolution of the schedule along the route"),
        "speed.narrow_width_beams": _f("beams", "a passage narrower than this (free width across the route) is "
                                       "sailed at speed.narrow_mps (0: off)", 0.0, 20.0),
        "speed.narrow_mps": _f("m/s", "speed limit in a passage narrower than speed.narrow_width_beams",
                               SPEED_FLOOR_MPS),
        "passage.min_width_beams": _f("beams", "a route through a passage narrower than this (free width across "
                                      "the route, outside the berthing stretch) is re-planned round it, else "
                                      "refused naming it (0: off)", 0.0, 20.0),
        "passage.clearance_beams_per_mps": _f("beams per m/s", "at speed v the hull keeps this * beam * v to the "
                                              "nearer side: the speed limit where a passage is close (0: off)",
                                              0.0, 10.0),
        "line_up_position_tolerance_m": _pos("m", "entry and approach points are reached only this close"),
        "line_up_yaw_tolerance_deg": _pos("deg", "entry and approach points are reached only this aligned"),
        "tolerance_preset": ParamSpec("str", "", "waypoint switching tolerances: cv1, cv2, cv3 (thesis appendix A) "
                                      "or custom", choices=("cv1", "cv2", "cv3", "custom"), live=True),
        "tolerance.custom_position_m": _arr("m", "custom: position switching tolerances over the route", above=0.0,
                                            live=True),
        "tolerance.custom_yaw_deg": _arr("deg", "custom: yaw switching tolerances over the route", above=0.0,
                                         live=True),
        "tolerance.cv1_position_m": _arr("m", "cv1 position switching tolerances", above=0.0, live=True),
        "tolerance.cv1_yaw_deg": _arr("deg", "cv1 yaw switching tolerances", above=0.0, live=True),
        "tolerance.cv2_position_m": _arr("m", "cv2 position switching tolerances", above=0.0, live=True),
        "tolerance.cv2_yaw_deg": _arr("deg", "cv2 yaw switching tolerances", above=0.0, live=True),
        "tolerance.cv3_position_m": _arr("m", "cv3 position switching tolerances", above=0.0, live=True),
        "tolerance.cv3_yaw_deg": _arr("deg", "cv3 yaw switching tolerances", above=0.0, live=True),
        "docked.position_m": _pos("m", "docked: within this distance of the berth (thesis 1.3)"),
        "docked.heading_deg": _pos("deg", "docked: within this heading of the berth (thesis 1.3)"),
        "docked.speed_mps": _pos("m/s", "docked: slower than this (at most 0.5 m/s, the ceiling of every "
                                         "berthing.* speed: a ship faster than its berthing legs is not at rest)", 0.5),
        "docked.hold_s": _nonneg("s", "docked: all of the above for this long (simulated)"),
        "corridor.enabled": _b("publish guidance/corridor (convex free water around ship and route ahead)"),
        "corridor.lookahead_m": _pos("m", "route length ahead covered, at most"),
        "corridor.lookahead_s": _pos("s", "... the distance sailed this long at the speed limit"),
        "corridor.min_lookahead_m": _pos("m", "... and at least this"),
        "corridor.max_half_width_m": _pos("m", "the region reaches at most this far from ship and route"),
        "corridor.sample_spacing_m": _pos("m", "route samples of the seed"),
        "corridor.max_cuts": _i("half-planes at most", 1, 10_000),
        "corridor.reuse_steps": _i("the last corridor answers again at most this many steps in a row while the "
                                   "waypoint is the same and ship and route ahead lie inside it (0: never)",
                                   0, 10**6, "steps"),
        "corridor.reuse_clearance_m": _f("m", "... while ship and route ahead are at least this far inside its edges",
                                         1e-3, None),
        "abort.enabled": _b("thrust authority check before and on the final approach (TEAM contract 6)"),
        "abort.share": _f("-", "abort when mpc/thrust_need exceeds this share of a limit", None, 1.0, above=0.0),
        "abort.hold_s": _pos("s", "the run ends after holding the stand-off point this long"),
        "abort.search_back_m": _pos("m", "stand-off: the clearest route point this far behind the ship"),
        "abort.current_heading_mps": _pos("m/s", "hold bow into an estimated current of at least this"),
        "abort.confirm_steps": _i("consecutive steps whose thrust needs all exceed the share before an abort",
                                  1, CONFIRM_STEPS_MAX),
        "abort.legs_checked": _i("legs before the berth on which the need is checked (1: the berth leg)", 1, 10**6),
    },
    "recorder": {
        "bag_directory": _s("bag directory to create (must not exist or be empty)"),
        "topics": _s("topics to record, comma-separated; * records every topic discovered"),
        "flush_period_s": _f("s", "wall seconds between chunk flushes (what a SIGKILL can lose)", MIN_PERIOD_S),
        "discovery_period_s": _f("s", "wall seconds between topic discovery passes", MIN_PERIOD_S),
        "diagnostics_period_s": _f("s", "wall seconds between its per-topic counts on /diagnostics", MIN_PERIOD_S),
        "transforms_from": _s("nav_msgs/Odometry topic whose pose becomes odom -> base_link on /tf in the bag "
                              "(and map -> odom on /tf_static); empty: no /tf"),
        "odom_frame": _s("the navigation estimate's frame (REP-105 odom; it coincides with map here)"),
    },
    "live_view": {
        "host": _s("address the Foxglove WebSocket server listens on (127.0.0.1: this machine only)"),
        "port": _i("port of the Foxglove WebSocket server (0: the system chooses, logged)", 0, 65535),
        "topics": _s("topics served, comma-separated"),
        "transforms_from": _s("nav_msgs/Odometry topic sent as odom -> base_link on /tf; empty: no /tf"),
        "odom_frame": _s("the navigation estimate's frame (REP-105 odom; it coincides with map here)"),
        "discovery_period_s": _f("s", "wall seconds between topic discovery passes", MIN_PERIOD_S),
        "diagnostics_period_s": _f("s", "wall seconds between its status on /diagnostics", MIN_PERIOD_S),
    },
}


SPECS = {section: {name: _bounded(spec) for name, spec in specs.items()} for section, specs in SPECS.items()}


def check_spec(section: str, name: str, value: object, source: str, key: str) -> None:
    """Refuse ``value`` for parameter ``name`` of ``section`` outside its spec (type, finiteness,
    range, choices): one line naming ``source`` and ``key``.  The same rule the node applies
    at its start-up, applied at the check, before any node starts."""
    spec = SPECS.get(section, {}).get(name)
    problem = spec.problem(value) if spec is not None else None
    if problem:
        raise ConfigError(source, key, problem)


def section_specs(section: str) -> dict[str, ParamSpec]:
    """The specs of one node section (KeyError naming the section when unknown)."""
    try:
        return SPECS[section]
    except KeyError:
        raise KeyError(f"no parameter specs for node section {section!r} (known: {sorted(SPECS)})") from None


def live_names(section: str) -> list[str]:
    """The parameters of ``section`` a node applies at run time."""
    return sorted(name for name, spec in section_specs(section).items() if spec.live)
