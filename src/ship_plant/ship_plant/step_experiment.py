"""Open-loop step experiment of thesis 4.1 (Fig. 4.1): one thruster DOF at a time.

For each DOF the command steps to its upper bound and the others stay zero; the plant runs
open loop for ``--duration`` seconds.  Printed per DOF: the steady-state velocity, the time
to reach 63.2 % of it (the response time) and the time constants of the linear part
(eigenvalues of M^-1 D, plus the thruster lag), so the nonlinear plant can be held beside
the linear theory.  A PNG like Fig. 4.1 is written when matplotlib is available.
"""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from ship_gnc_common.errors import ConfigError
from ship_gnc_common.stack_config import resolve_vessel_file
from ship_gnc_model.dynamics import ModelOptions, ShipModel
from ship_gnc_model.vessel import Vessel, load_vessel
from ship_plant.simulator import PlantSimulator

DOF_NAMES = ("surge", "sway", "yaw")
VELOCITY_UNITS = ("m/s", "m/s", "rad/s")


@dataclass(frozen=True)
class StepResponse:
    """Result of one step test."""

    dof: str
    command: list[float]
    steady_velocity: float  # u, v (m/s) or r (rad/s) at the end
    response_time_s: float  # time to 63.2 % of steady_velocity
    times_s: list[float]
    velocities: list[list[float]]  # [u, v, r] per sample


def step_response(vessel: Vessel, dof: int, magnitude: float, duration_s: float, dt_s: float,
                  sample_s: float, options: ModelOptions | None = None) -> StepResponse:
    """Run the open-loop step in ``dof`` (0 surge, 1 sway, 2 yaw) from rest."""
    sim = PlantSimulator(ShipModel(vessel, options), dt_s, np.zeros(9))
    command = np.zeros(3)
    command[dof] = magnitude
    times, vels = [0.0], [[0.0, 0.0, 0.0]]
    for _ in range(int(round(duration_s / sample_s))):
        sim.advance(command, sample_s)
        times.append(sim.time_s)
        vels.append([float(v) for v in sim.x[3:6]])
    series = np.array(vels)[:, dof]
    final = float(series[-1])
    reached = np.nonzero(np.abs(series) >= 0.632 * abs(final))[0]
    t63 = float(times[reached[0]]) if final != 0.0 and reached.size else float("nan")
    return StepResponse(DOF_NAMES[dof], command.tolist(), final, t63, times, vels)


def run_experiment(vessel: Vessel, duration_s: float, dt_s: float, sample_s: float) -> list[StepResponse]:
    """The three step tests of thesis 4.1 at the vessel's upper thrust bounds."""
    upper = vessel.thrusters.max_force
    return [step_response(vessel, dof, float(upper[dof]), duration_s, dt_s, sample_s) for dof in range(3)]


def report(vessel: Vessel, results: list[StepResponse]) -> str:
    """Human-readable table with the linear time constants beside the measured ones."""
    lam = vessel.linear_time_constants_s
    lines = [
        f"Open-loop step experiment (thesis 4.1), vessel '{vessel.name}'",
        "time constants of M^-1 D (linear part), fastest first: "
        + ", ".join(f"{t:.1f} s" for t in lam),
        f"thruster lag time constants: {vessel.thrusters.time_constants_s.tolist()} s",
        f"{'step':>6} {'command':>12} {'steady velocity':>18} {'t63 (s)':>9}",
    ]
    for r in results:
        dof = DOF_NAMES.index(r.dof)
        lines.append(f"{r.dof:>6} {r.command[dof]:12.3g} {r.steady_velocity:12.4f} {VELOCITY_UNITS[dof]:<5} "
                     f"{r.response_time_s:9.1f}")
    fastest = min(results, key=lambda r: r.response_time_s)
    lines.append(f"fastest response: {fastest.dof} (thesis 4.1: the yaw rate responds fastest)")
    return "\n".join(lines)


def plot(results: list[StepResponse], path: Path) -> bool:
    """Fig. 4.1-style PNG of u, v, r for the three tests; False without matplotlib."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return False
    fig, axes = plt.subplots(3, 1, figsize=(8, 8), sharex=True)
    styles = ("-", "-.", "--")
    for r, style in zip(results, styles):
        v = np.array(r.velocities)
        for i, ax in enumerate(axes):
            ax.plot(r.times_s, v[:, i], style, label=f"step in {r.dof}")
    for ax, name, unit in zip(axes, ("u", "v", "r"), VELOCITY_UNITS):
        ax.set_ylabel(f"{name} ({unit})")
        ax.grid(True)
    axes[0].legend()
    axes[-1].set_xlabel("time (s)")
    fig.suptitle("Open-loop step responses (cf. thesis Fig. 4.1)")
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return True


def main(argv: list[str] | None = None) -> int:
    """``step_experiment --vessel NAME|FILE [--out DIR]``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vessel", default="ropax_ferry", help="vessel name in config/vessels or a YAML path")
    parser.add_argument("--duration", type=float, default=5000.0, help="seconds per test (thesis: 5000)")
    parser.add_argument("--dt", type=float, default=0.1, help="integration step (s)")
    parser.add_argument("--sample", type=float, default=1.0, help="sampling period of the output (s)")
    parser.add_argument("--out", type=Path, default=None, help="directory for step_responses.json/.png")
    args = parser.parse_args(argv)
    try:
        vessel = load_vessel(resolve_vessel_file(args.vessel))
    except ConfigError as exc:
        print(f"step_experiment: {exc}", file=sys.stderr)
        return 2
    results = run_experiment(vessel, args.duration, args.dt, args.sample)
    print(report(vessel, results))
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "step_responses.json").write_text(json.dumps([asdict(r) for r in results]))
        if plot(results, args.out / "step_responses.png"):
            print(f"figure: {args.out / 'step_responses.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
