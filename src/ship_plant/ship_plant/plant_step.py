"""The plant as one pure step object (no rclpy): the lockstep protocol around the simulator.

Lockstep (deterministic; the plant is the clock): at step ``t_k`` the block measures once
(noise drawn once per step), the measurement goes out stamped ``t_k``, commands are offered
until one stamped exactly ``t_k`` passed :class:`CommandGate` (a repeat for the same step
replaces the held command), and :meth:`PlantBlock.finish_step` integrates one step with
the command :class:`CommandHold` gives (the last valid one, zero after the timeout).  A
step that ends without a valid command counts as missed.  Realtime: :meth:`tick`
integrates ``integration_dt_s`` and a command is accepted when stamped within
``[now - command_max_age, now]``.

Output guard: a measurement that is not finite (a plant driven to overflow) is never
returned; :class:`PlantDiverged` names the sim time instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ship_gnc_common.stamps import NS_PER_S, TIME_MAX_NS, all_finite, seconds_to_ns
from ship_gnc_model.dynamics import ShipModel
from ship_plant.command_gate import CommandGate, CommandHold, Rejection
from ship_plant.settings import PlantSettings
from ship_plant.simulator import Measurement, PlantSimulator


class PlantDiverged(ArithmeticError):
    """The plant's state is no longer finite: nothing more can be published."""


@dataclass(frozen=True, slots=True)
class CommandInput:
    """One ``ship/thrust_cmd``: stamp, frame, ``tau`` (FRD) and whether the out-of-plane
    components were finite."""

    stamp_ns: int
    frame_id: str
    tau: np.ndarray
    planar_finite: bool = True


@dataclass(frozen=True, slots=True)
class PlantOutput:
    """What the plant publishes for step ``stamp_ns``."""

    stamp_ns: int
    measurement: Measurement


class PlantBlock:
    """Simulator + command gate + hold + the step bookkeeping of either clock mode."""

    def __init__(self, cfg: PlantSettings, model: ShipModel, x0: np.ndarray | None = None,
                 compiled: bool = False) -> None:
        self.cfg = cfg
        x0 = np.concatenate([cfg.start_eta, np.zeros(6)]) if x0 is None else np.asarray(x0, dtype=float)
        self.sim = PlantSimulator(model, cfg.integration_dt_s, x0, cfg.disturbances, cfg.noise, cfg.seed,
                                  compiled=compiled)
        self.lockstep = cfg.clock_mode == "lockstep"
        self.step_ns = seconds_to_ns(cfg.step_period_s)
        self.dt_ns = seconds_to_ns(cfg.integration_dt_s)
        self.max_age_ns = seconds_to_ns(cfg.command_max_age_s)
        self.sim_ns = 0
        self.missed_steps = 0
        self.first_missed_ns: int | None = None  # the sim time of the first step that went unanswered
        self.gate = CommandGate(cfg.base_frame)
        self.hold = CommandHold(seconds_to_ns(cfg.command_timeout_s))
        self.command_received = False  # a valid command for the current step came
        self.output: PlantOutput | None = None

    def measure(self) -> PlantOutput:
        """Measure now (the step's one noise draw); raises PlantDiverged when not finite."""
        m = self.sim.measure()
        if not all_finite(m.eta, m.nu, m.tau, m.eta_true, m.nu_true):
            raise PlantDiverged(f"the plant's state is not finite at t = {self.sim_ns / NS_PER_S:.1f} s "
                                f"(disturbances or model parameters out of range)")
        self.output = PlantOutput(self.sim_ns, m)
        return self.output

    def offer_command(self, cmd: CommandInput) -> Rejection | None:
        """Gate one command: None when accepted (it is then held), else the counted reason."""
        if self.lockstep:
            reason = self.gate.check(cmd.frame_id, cmd.stamp_ns, cmd.tau, cmd.planar_finite, step_ns=self.sim_ns)
        else:
            reason = self.gate.check(cmd.frame_id, cmd.stamp_ns, cmd.tau, cmd.planar_finite, now_ns=self.sim_ns,
                                     max_age_ns=self.max_age_ns)
        if reason is None:
            self.hold.accept(cmd.tau, self.sim_ns)
            self.command_received = True
        return reason

    @property
    def first_command_pending(self) -> bool:
        """No command was ever accepted (the graph is still connecting)."""
        return self.gate.accepted == 0

    def finish_step(self) -> None:
        """Lockstep: integrate one control step with the held command (missed if none came)."""
        if not self.command_received:
            self.missed_steps += 1
            if self.first_missed_ns is None:
                self.first_missed_ns = self.sim_ns
        self._advance(self.step_ns)

    def tick(self) -> PlantOutput | None:
        """Realtime: integrate one ``integration_dt``; the measurement when a step falls due."""
        self._advance(self.dt_ns)
        if self.sim_ns % self.step_ns == 0:
            return self.measure()
        return None

    def _advance(self, duration_ns: int) -> None:
        if self.sim_ns + duration_ns > TIME_MAX_NS:  # stamps must stay builtin_interfaces/Time
            raise PlantDiverged(f"sim time would pass the builtin_interfaces/Time range at "
                                f"t = {self.sim_ns / NS_PER_S:.0f} s")
        command = self.hold.current(self.sim_ns)
        self.sim.advance(command, duration_ns / NS_PER_S)
        self.sim_ns += duration_ns
        self.command_received = False

    def diagnostics(self) -> tuple[str, dict[str, str]]:
        """The status message and values (all numbers finite by construction)."""
        rejected = self.gate.rejected
        message = "ok"
        if self.hold.timed_out:
            message = "command timeout: zero thrust"
        elif sum(rejected.values()):
            message = "thrust commands rejected"
        values = {
            "sim_time_s": f"{self.sim_ns / NS_PER_S:.3f}",
            "commands_accepted": str(self.gate.accepted),
            "commands_rejected": str(sum(rejected.values())),
            "missed_steps": str(self.missed_steps),
            "command_timed_out": str(self.hold.timed_out).lower(),
        }
        if self.first_missed_ns is not None:
            values["first_missed_step_s"] = f"{self.first_missed_ns / NS_PER_S:.3f}"
        if self.hold.last_valid_ns is not None:  # the hold and its timeout run from here
            values["last_command_s"] = f"{self.hold.last_valid_ns / NS_PER_S:.3f}"
        values.update({f"rejected_{r.value}": str(n) for r, n in sorted(rejected.items())})
        return message, values
