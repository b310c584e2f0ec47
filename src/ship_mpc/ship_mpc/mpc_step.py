"""The MPC as one pure step object (no rclpy): navigation state at t_k -> command at t_k.

Per-step rules owned here (the node only decodes the message and publishes the answer):

* a state with the stamp already answered gets the same command again (a lockstep repeat);
* a stamp outside the ``Time`` range, older than the last answered step, or newer than the
  clock by more than the tolerance is rejected, counted and **not answered**; it never
  becomes the last step, so the plant's real steps after it are served as before;
* a state older than ``state_max_age`` (against the clock), a non-finite state or
  reference, or a stamp spacing that differs from the controller's ``Ts`` is rejected and
  counted, and answered (stamped ``t_k``, so the plant can go on) with the fallback: the
  last safe command for one step, zero after that;
* output guard: a command is finite or it is zero (counted).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from ship_gnc_common.nav_state import NavState
from ship_gnc_common.stamps import NS_PER_S, StampCheck, finite_diagnostics, seconds_to_ns
from ship_mpc.controller import MpcController, MpcStep


@dataclass(frozen=True, slots=True)
class MpcInput:
    """One control step's inputs: the decoded ``navigation/state`` (more inputs are fields here)."""

    nav: NavState


@dataclass(frozen=True, slots=True)
class MpcAnswer:
    """The command for step ``stamp_ns`` and how it came about."""

    stamp_ns: int
    u: np.ndarray  # [X, Y, N] FRD, N and N*m
    repeat: bool = False  # the same answer as before to a repeated stamp
    step: MpcStep | None = None  # the controller's step when it solved one
    rejected: str | None = None  # the reason when the fallback answered a rejected state


def spacing_problem(spacing_ns: int, ts_ns: int) -> str:
    """The message naming a state-stamp spacing that is not the MPC's Ts."""
    return (f"navigation states {spacing_ns / NS_PER_S:g} s apart but the MPC's Ts is {ts_ns / NS_PER_S:g} s "
            f"(the plant's step_period_s must equal the MPC's sample_time_s)")


@dataclass
class MpcBlock:
    """Repeat / stale / future / non-finite / spacing rules and the fallback around a controller."""

    controller: MpcController
    state_max_age_ns: int
    future_tolerance_ns: int
    rejected: Counter = field(default_factory=Counter)
    status_counts: Counter = field(default_factory=Counter)
    non_finite_outputs: int = 0
    max_slack: float = 0.0  # over the whole run: a sampled last-step value would miss peaks

    def __post_init__(self) -> None:
        self.ts_ns = seconds_to_ns(self.controller.settings.sample_time_s)
        self._stamps = StampCheck(self.future_tolerance_ns, self.rejected)
        self.last_stamp_ns: int | None = None
        self.last_answer: MpcAnswer | None = None
        self.last_step: MpcStep | None = None
        self.last_problem = ""  # the latest rejection, in words (the node logs it)
        self._safe_u = np.zeros(3)
        self._bad_in_a_row = 0
        self._started = False

    def step(self, inp: MpcInput, now_ns: int | None) -> MpcAnswer | None:
        """The command for ``inp``'s step, or None when the stamp itself is refused."""
        nav = inp.nav
        stamp = nav.stamp_ns
        if stamp == self.last_stamp_ns and self.last_answer is not None:
            a = self.last_answer
            return MpcAnswer(a.stamp_ns, a.u, repeat=True)
        reason = self._stamps.check(stamp, self.last_stamp_ns, now_ns)
        if reason is not None:
            self._reject(reason, f"stamp {stamp / NS_PER_S:.3f} s refused ({reason})")
            return None
        if now_ns is not None and now_ns - stamp > self.state_max_age_ns:
            return self._fallback(stamp, "stale", f"{(now_ns - stamp) / NS_PER_S:.1f} s old")
        if not math.isfinite(float(nav.state.sum() + nav.reference_b.sum() + nav.origin_ned.sum())):
            return self._fallback(stamp, "non_finite", "NaN/Inf in state or reference")
        if self.last_stamp_ns is not None and stamp - self.last_stamp_ns != self.ts_ns:
            return self._fallback(stamp, "spacing", spacing_problem(stamp - self.last_stamp_ns, self.ts_ns))
        if not self._started:
            self.controller.reset(nav.state[15:18])  # continue from the thrust the ship has
            self._started = True
        step = self.controller.step(nav.state, nav.reference_b)
        self.last_step = step
        self.max_slack = max(self.max_slack, step.slack)
        self.status_counts[step.status] += 1
        self._bad_in_a_row = 0
        u = self._guard(step.u)
        self._safe_u = u
        return self._answer(MpcAnswer(stamp, u, step=step))

    def reject_malformed(self, detail: str) -> None:
        """Count a message that could not be decoded (wrong size, layout or stamp field)."""
        self._reject("malformed", detail)

    def _reject(self, reason: str, detail: str) -> None:
        self.rejected[reason] += 1
        self.last_problem = f"rejected navigation state ({reason}): {detail}"

    def _fallback(self, stamp: int, reason: str, detail: str) -> MpcAnswer:
        """Hold the last safe command for one bad step, then zero; the step counts as answered."""
        self._reject(reason, detail)
        self._bad_in_a_row += 1
        u = self._safe_u if self._bad_in_a_row == 1 else np.zeros(3)
        self.controller.reset(u)
        self._started = True
        return self._answer(MpcAnswer(stamp, self._guard(u), rejected=reason))

    def _guard(self, u: np.ndarray) -> np.ndarray:
        if np.all(np.isfinite(u)):
            return u
        self.non_finite_outputs += 1
        return np.zeros(3)

    def _answer(self, answer: MpcAnswer) -> MpcAnswer:
        self.last_stamp_ns, self.last_answer = answer.stamp_ns, answer
        return answer

    def diagnostics(self) -> dict[str, str]:
        """Counters and the last solve, every number finite (output guard)."""
        values = {"steps": str(sum(self.status_counts.values())),
                  "rejected": str(sum(self.rejected.values())),
                  "fallbacks": str(self.status_counts["shifted"] + self.status_counts["zero"]),
                  "non_finite_outputs": str(self.non_finite_outputs)}
        values.update({f"rejected_{k}": str(v) for k, v in sorted(self.rejected.items())})
        values.update({f"status_{k}": str(v) for k, v in sorted(self.status_counts.items())})
        values["slack_max"] = f"{self.max_slack:.6g}"
        if self.last_step is not None:
            s = self.last_step
            values.update({"status": s.status, "solver_status": s.solver_status, "iterations": str(s.iterations),
                           "solve_time_ms": f"{s.solve_time_s * 1e3:.4f}", "slack": f"{s.slack:.6g}"})
        kept, dropped = finite_diagnostics(values)
        if dropped:
            kept["non_finite_values_dropped"] = str(dropped)
        return kept
