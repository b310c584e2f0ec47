"""The thesis's control experiments (4.2, 4.3, 4.5 and noise), printed beside its figures.

``mpc_experiments [--vessel ropax_ferry] [--json FILE]`` runs, in one process on the
pure blocks (see closed_loop.py):

1. the step to [50 m, 50 m, 50 deg] from rest with the plain MPC (thesis 4.2), the
   integral-action MPC with the thesis's own weights, and with the default scaled weights;
2. the constant bias test (thesis 4.5) and a bisection per DOF for the largest bias under
   which the step still converges (final error < 0.5 m and 0.5 deg after 3000 s);
3. measurement noise (0.5 m, 0.5 deg) with and without the estimator.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import asdict, dataclass

import numpy as np

from ship_gnc_common.errors import ConfigError
from ship_gnc_common.stack_config import node_defaults, resolve_vessel_file
from ship_gnc_model.vessel import Vessel, load_vessel
from ship_gnc_sim.closed_loop import ClosedLoopRun, converged, simulate, step_metrics
from ship_mpc.controller import MpcSettings
from ship_mpc.settings import mpc_settings
from ship_navigation.settings import navigation_settings
from ship_plant.disturbances import DisturbanceSettings, NoiseSettings

DEG = math.pi / 180.0
STEP_REFERENCE = np.array([50.0, 50.0, 50.0 * DEG])  # thesis 4.2/4.3: [50 m, 50 m, 50 deg]
THESIS_BIAS_BOUND = np.array([1e6, 1e5, 1e5])  # thesis 4.5
THESIS_FIGURES = {
    "plain (thesis 4.2)": "surge 82 % overshoot, sway 3.9 %, yaw 0.2 %; rise 14.3 / 66.1 / 66.8 s; "
                          "static error (surge reaches 25 of 50 m)",
    "integral action (thesis 4.3)": "overshoot 0.47 / 0.01 / 0 %; rise 222.8 / 235.5 / 814.4 s",
}


def controller_settings(vessel: Vessel, **overrides: object) -> MpcSettings:
    """MPC settings from the stack file's ``mpc`` section with ``overrides`` (dotted names)."""
    params = node_defaults("mpc")
    params.update(overrides)
    return mpc_settings(params, vessel, "mpc_experiments")


@dataclass(frozen=True)
class StepRow:
    """One line of the step-test table."""

    variant: str
    overshoot_pct: list[float]
    rise_time_s: list[float]
    final_error: list[float]  # m, m, deg
    converged: bool


def step_row(name: str, run: ClosedLoopRun) -> StepRow:
    """Figures of a step run, per DOF (north, east, heading)."""
    times, eta = run.array("times_s"), run.array("eta")
    metrics = [step_metrics(times, eta[:, i], 0.0, STEP_REFERENCE[i]) for i in range(3)]
    final = [m.final_error for m in metrics]
    final[2] /= DEG
    return StepRow(name, [m.overshoot_pct for m in metrics], [m.rise_time_s for m in metrics], final,
                   converged(run, STEP_REFERENCE, 0.5, 0.5 * DEG))


def step_tests(vessel: Vessel, duration_s: float) -> list[StepRow]:
    """Thesis 4.2 and 4.3 on ``vessel`` plus the default controller."""
    variants = {
        "plain (thesis 4.2)": controller_settings(vessel, formulation="plain"),
        # the thesis's controller: its weights, its set-point and its vessel-parallel prediction
        "integral action, thesis weights": controller_settings(vessel, weights_preset="thesis", prediction="parallel",
                                                               reference_mode="setpoint"),
        "integral action, scaled (default)": controller_settings(vessel),
    }
    return [step_row(name, simulate(vessel, s, STEP_REFERENCE, duration_s)) for name, s in variants.items()]


def bias_converges(vessel: Vessel, settings: MpcSettings, bias: np.ndarray, duration_s: float) -> bool:
    """Does the step test converge under the constant earth-fixed bias ``b``?"""
    run = simulate(vessel, settings, STEP_REFERENCE, duration_s, disturbances=DisturbanceSettings(bias_ned=bias))
    return converged(run, STEP_REFERENCE, 0.5, 0.5 * DEG)


def bias_bound(vessel: Vessel, settings: MpcSettings, dof: int, duration_s: float,
               low: float = 1e3, high: float = 1e11, iterations: int = 14) -> float:
    """Largest bias in one DOF (N or N*m) that still converges, by bisection in log scale."""
    def ok(value: float) -> bool:
        bias = np.zeros(3)
        bias[dof] = value
        return bias_converges(vessel, settings, bias, duration_s)

    if not ok(low):
        return 0.0
    if ok(high):
        return high
    for _ in range(iterations):
        mid = math.sqrt(low * high)
        low, high = (mid, high) if ok(mid) else (low, mid)
    return low


def noise_study(vessel: Vessel, duration_s: float) -> dict[str, dict[str, float]]:
    """Step test with 0.5 m / 0.5 deg measurement noise, estimator off and on."""
    settings = controller_settings(vessel)
    noise = NoiseSettings(enabled=True, position_sigma_m=0.5, heading_sigma_rad=0.5 * DEG,
                          velocity_sigma_mps=0.05, yaw_rate_sigma_radps=0.05 * DEG)
    estimator = navigation_settings(node_defaults("navigation"), "mpc_experiments").estimator
    out = {}
    for name, est in (("estimator off", None), ("estimator on", estimator)):
        run = simulate(vessel, settings, STEP_REFERENCE, duration_s, noise=noise, estimator=est, seed=1)
        eta, cmd = run.array("eta"), run.array("tau_cmd")
        settled = slice(len(eta) // 2, None)  # the second half of the run: after the step
        err = eta[settled] - STEP_REFERENCE
        bound = vessel.thrusters.max_force
        out[name] = {
            "max_position_error_m": float(np.max(np.hypot(err[:, 0], err[:, 1]))),
            "max_heading_error_deg": float(np.max(np.abs(err[:, 2])) / DEG),
            "thrust_std_share_of_bound": float(np.max(np.std(cmd[settled], axis=0) / bound)),
        }
    return out


def report(vessel: Vessel, rows: list[StepRow], bounds: list[float], noise: dict) -> str:
    """The tables as text."""
    lines = [f"Step to [50 m, 50 m, 50 deg] from rest, vessel '{vessel.name}'",
             f"{'variant':36} {'overshoot N/E/psi (%)':>24} {'rise 10-90 % (s)':>24} "
             f"{'final error (m, m, deg)':>26} conv"]
    for r in rows:
        lines.append(f"{r.variant:36} {'/'.join(f'{v:.2f}' for v in r.overshoot_pct):>24} "
                     f"{'/'.join(f'{v:.0f}' for v in r.rise_time_s):>24} "
                     f"{', '.join(f'{v:.3g}' for v in r.final_error):>26} {'yes' if r.converged else 'no'}")
    lines += [f"thesis: {k}: {v}" for k, v in THESIS_FIGURES.items()]
    lines.append("Largest constant bias b (earth-fixed, thesis 2.30) under which the step converges:")
    for name, ours, theirs, unit in zip(("north", "east", "yaw"), bounds, THESIS_BIAS_BOUND, ("N", "N", "N*m")):
        lines.append(f"  {name:5}: ours {ours:10.3g} {unit:4}  thesis {theirs:8.3g} {unit}")
    lines.append("Measurement noise 0.5 m / 0.5 deg (second half of the step run):")
    for name, figures in noise.items():
        lines.append(f"  {name:14}: max position error {figures['max_position_error_m']:.2f} m, heading "
                     f"{figures['max_heading_error_deg']:.2f} deg, thrust std "
                     f"{100 * figures['thrust_std_share_of_bound']:.2f} % of the bound")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``mpc_experiments``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vessel", default="ropax_ferry")
    parser.add_argument("--duration", type=float, default=3000.0, help="sim seconds per run")
    parser.add_argument("--json", default=None, help="also write the figures to this file")
    args = parser.parse_args(argv)
    try:
        vessel = load_vessel(resolve_vessel_file(args.vessel))
        rows = step_tests(vessel, args.duration)
        default = controller_settings(vessel)
        bounds = [bias_bound(vessel, default, dof, args.duration) for dof in range(3)]
        noise = noise_study(vessel, args.duration)
    except ConfigError as exc:
        print(f"mpc_experiments: {exc}", file=sys.stderr)
        return 2
    print(report(vessel, rows, bounds, noise))
    if args.json:
        with open(args.json, "w") as handle:
            json.dump({"steps": [asdict(r) for r in rows], "bias_bounds": bounds, "noise": noise}, handle, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
