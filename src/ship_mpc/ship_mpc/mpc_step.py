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
* a corridor (``guidance/corridor``, map ENU polygon) and a speed limit
  (``guidance/speed_limit``) become the controller's obstacle and speed rows; once one has
  arrived, a stale one (older than ``corridor_max_age`` against the state) or a malformed
  one is handled like a stale state: counted, and the fallback answers;
* a corridor that does not hold the ship's own hull at the state (``corridor_check``) is
  refused the same way (``corridor_off_hull``);
* lockstep (``constraints.match: exact``, :attr:`MpcBlock.match_exact`): guidance's inputs
  are kept per step (:meth:`MpcBlock.offer`) and a state is answered with the corridor, speed
  limit and reference path stamped with *its* step, never another step's (one that is
  missing is ``<name>_lost``); :meth:`MpcBlock.waiting` says when a state must wait for its
  step's inputs (one of that kind has come before, this step's has not); an input stamped
  before the step answered (``<name>_out_of_order``), off the ``Ts`` grid of the steps or
  beyond the clock's tolerance (``<name>_no_step``) is refused and counted, never kept and
  never waited on.  Otherwise (``latest``) the newest input answers, judged by its age;
* the thrust need (``mpc/thrust_need``) is estimated from every solved state;
* output guard: a command is finite or it is zero (counted).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from ship_gnc_common.nav_state import NavState
from ship_gnc_common.param_specs import SPEED_FLOOR_MPS
from ship_gnc_common.stamps import NS_PER_S, StampCheck, all_finite, finite_diagnostics, seconds_to_ns
from ship_mpc.controller import MpcController, MpcStep, StepLimits
from ship_mpc.corridor_check import off_hull
from ship_mpc.obstacle_rows import corridor_in_vessel_frame
from ship_mpc.reference_path import sample_path
from ship_mpc.thrust_authority import ThrustAuthority, ThrustNeed

# steps in a row answered by a fallback (a rejected input or an unsolved QP) after which the
# MPC has failed: ``ship-gnc run`` and the direct run name it (outcome ``node failed``) instead
# of a silent time limit (issue 18: 328 fallback steps, nothing named).  5 steps are 50 s at
# the default Ts; the scenarios' runs have at most one in a row (docs/safety.md)
FALLBACK_STREAK_LIMIT = 5
NO_SPEED_LIMIT_MPS = 1e3  # an infinite limit (none in force) becomes this
GUIDANCE_INPUTS = ("corridor", "speed_limit", "reference_path")
STEPS_KEPT = 8  # lockstep: guidance's inputs kept for this many steps ahead (memory bound)
# a speed limit below this (m/s) is malformed, not a limit: 1 cm/s is below any speed a
# ship's log or GNSS resolves, and a 1e-300 m/s row would make the QP's speed rows degenerate
SPEED_LIMIT_FLOOR_MPS = SPEED_FLOOR_MPS


@dataclass(frozen=True, slots=True)
class Stamped:
    """A guidance input with its stamp: the corridor's vertices (M, 2, map ENU), the
    speed limit ``[surge, sway]`` (m/s) or the reference path (n, 4: each pose's time after
    the stamp in s, then ``[N, E, psi]``)."""

    stamp_ns: int
    value: np.ndarray


@dataclass(frozen=True, slots=True)
class MpcInput:
    """One control step's inputs: the decoded ``navigation/state``, the latest corridor and
    speed limit from guidance (None: none received), the berth heading (NED, for the thrust need)."""

    nav: NavState
    corridor: Stamped | None = None
    speed_limit: Stamped | None = None
    berth_psi_ned: float | None = None
    reference_path: Stamped | None = None  # guidance/reference_path (reference_mode trajectory)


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
    clipped_outputs: int = 0  # commands the output guard brought back inside the thruster limits
    max_slack: float = 0.0  # over the whole run: a sampled last-step value would miss peaks
    corridor_max_age_ns: int = 30 * NS_PER_S
    authority: ThrustAuthority | None = None
    last_need: ThrustNeed | None = None
    last_need_stamp_ns: int = 0  # the step whose state gave ``last_need``
    slack_counts: Counter = field(default_factory=Counter)  # steps with a slack, per group
    hard_infeasible: int = 0  # steps whose hard problem was infeasible (the soft one answered)
    hard_iteration_limit: int = 0  # steps whose hard solve stopped at the iteration limit (the soft one answered)
    match_exact: bool = False  # lockstep: guidance's inputs are used only for the step they name
    guidance_expected: bool = False  # guidance is known to be there (its reference path has a publisher)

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
        self._had = {"corridor": False, "speed_limit": False, "reference_path": False}
        self.fallback_streak = self.fallback_streak_max = 0  # steps answered by a fallback in a row
        self.fallback_why = ""
        self._last_solved: tuple | None = None  # (nav, limits, reference) of the last step solved
        self.last_off_hull_m = 0.0  # how far outside its corridor the hull stood, at the last refusal
        self._u_limits: tuple | None = None  # _guard's: (the settings, u_min, u_max as Python floats)
        # guidance's inputs as offered: the latest of each kind, and (lockstep) each kind by step
        self._latest: dict[str, Stamped | None] = dict.fromkeys(GUIDANCE_INPUTS)
        self._by_step: dict[str, dict[int, Stamped]] = {name: {} for name in GUIDANCE_INPUTS}

    def _arrival(self, name: str, got: Stamped | None, stamp_ns: int) -> str | None:
        """``<name>_lost`` when one came before and none is there now, ``<name>_stale`` when it is
        older than ``corridor_max_age`` against the state or newer than it; else None."""
        if got is None:
            return f"{name}_lost" if self._had[name] else None
        self._had[name] = True
        if stamp_ns - got.stamp_ns > self.corridor_max_age_ns or got.stamp_ns > stamp_ns:
            return f"{name}_stale"
        return None

    def _limits(self, inp: MpcInput) -> tuple[StepLimits | None, str | None]:
        """The step's rows from guidance's inputs, or the reason to fall back (the corridor's
        checked first, then the speed limit's)."""
        normals = offsets = speed = None
        stamp = inp.nav.stamp_ns
        got = inp.corridor
        problem = self._arrival("corridor", got, stamp)
        if problem is not None:
            return None, problem
        if got is not None:
            if not all_finite(got.value):  # NaN or Inf
                return None, "corridor_non_finite"
            try:
                normals, offsets = corridor_in_vessel_frame(got.value, inp.nav.origin_ned)
            except ValueError:
                return None, "corridor_malformed"
            hull = self.controller.settings.hull_points_body
            if hull is not None and len(hull):  # the corridor must hold this ship, here (corridor_check)
                s = self.controller.settings
                outside = off_hull(normals, offsets, inp.nav.state[9:12], hull, 2.0 * float(np.abs(hull[:, 1]).max()),
                                   s.corridor_hull_tolerance_m, s.corridor_hull_tolerance_beams)
                if outside is not None:
                    self.last_off_hull_m = outside
                    return None, "corridor_off_hull"
        got = inp.speed_limit
        problem = self._arrival("speed_limit", got, stamp)
        if problem is not None:
            return None, problem
        if got is not None:
            values = got.value.ravel().tolist()  # a few numbers: Python's tests cost less than numpy's
            if any(map(math.isnan, values)):  # an infinite limit is none in force
                return None, "speed_limit_non_finite"
            if got.value.shape != (2,) or any(not v >= SPEED_LIMIT_FLOOR_MPS for v in values):
                return None, "speed_limit_malformed"
            surge, sway = float(values[0]), float(values[1])
            speed = (min(surge, NO_SPEED_LIMIT_MPS), min(sway, NO_SPEED_LIMIT_MPS))
        if normals is None and speed is None:
            return None, None
        return StepLimits(normals, offsets, speed), None

    def _reference(self, inp: MpcInput) -> tuple[np.ndarray | None, str | None]:
        """The reference over the horizon (N + 1, 3, vessel-parallel) from guidance/reference_path,
        sampled at this step's prediction times; None before any path came (the navigation
        state's set-point then stands, e.g. the fixed-reference experiments); or the reason
        to fall back (lost, stale, malformed: as the corridor's)."""
        got = inp.reference_path
        stamp = inp.nav.stamp_ns
        problem = self._arrival("reference_path", got, stamp)
        if problem is not None or got is None:
            return None, problem
        value = got.value
        if value.ndim != 2 or value.shape[1] != 4:
            return None, "reference_path_malformed"
        s = self.controller.settings
        try:
            ref = sample_path(value[:, 0] + (got.stamp_ns - stamp) / NS_PER_S, value[:, 1:], inp.nav.origin_ned,
                              s.sample_time_s, s.horizon_steps)
        except ValueError:
            return None, "reference_path_malformed"
        return ref, None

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
        limits, problem = self._limits(inp)
        if problem is not None:
            return self._fallback(stamp, problem, f"guidance input refused ({problem})")
        reference = None
        if self.controller.settings.reference_mode == "trajectory":
            reference, problem = self._reference(inp)
            if problem is not None:
                return self._fallback(stamp, problem, f"guidance input refused ({problem})")
        if not self._started:
            self.controller.reset(nav.state[15:18])  # continue from the thrust the ship has
            self._started = True
        self._last_solved = (nav, limits, reference)
        step = self.controller.step(nav.state, nav.reference_b, limits, reference)
        self.last_step = step
        self.max_slack = max(self.max_slack, step.slack)
        for group, value in step.slacks.items():
            if value > self.controller.settings.slack_tolerance:
                self.slack_counts[group] += 1
        self.hard_infeasible += int(step.hard_infeasible)
        self.hard_iteration_limit += int(step.hard_iteration_limit)
        if self.authority is not None and inp.berth_psi_ned is not None:
            need = self.authority.update(nav.state, float(nav.origin_ned[2]), inp.berth_psi_ned, nav.estimates)
            if need is not None and all_finite(need.need):
                self.last_need, self.last_need_stamp_ns = need, stamp
        self.status_counts[step.status] += 1
        self._bad_in_a_row = 0
        self._streak(step.status != "optimal", f"QP {step.status} ({step.solver_status})")
        u = self._guard(step.u)
        self._safe_u = u
        return self._answer(MpcAnswer(stamp, u, step=step))

    def _streak(self, fallback: bool, why: str) -> None:
        self.fallback_streak = self.fallback_streak + 1 if fallback else 0
        if self.fallback_streak > self.fallback_streak_max:
            self.fallback_streak_max, self.fallback_why = self.fallback_streak, why

    def failure(self) -> str | None:
        """Why the MPC has failed (its fallback answered :data:`FALLBACK_STREAK_LIMIT` steps in
        a row at some point of the run), or None."""
        if self.fallback_streak_max < FALLBACK_STREAK_LIMIT:
            return None
        return f"answered its fallback {self.fallback_streak_max} steps in a row (last: {self.fallback_why})"

    def trial_problem(self, candidate: MpcController) -> str | None:
        """Why ``candidate`` (a controller built with a live parameter set) must not take over:
        one solve on the last solved state, limits and reference does not come back optimal with a finite
        command (``scaled.slack_linear 1e308`` made every later step the fallback, issue 18).
        None when it solves, or when no step has been solved yet (nothing to try it on)."""
        if self._last_solved is None:
            return None
        nav, limits, reference = self._last_solved
        candidate.reset(self.controller.u_prev)
        try:
            step = candidate.step(nav.state, nav.reference_b, limits, reference)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
            return f"one solve on the current state failed: {exc}"
        if step.status != "optimal" or not np.all(np.isfinite(step.u)):
            return (f"one solve on the current state with these values gave {step.status} "
                    f"({step.solver_status}), not an optimal finite command")
        return None

    def offer(self, name: str, got: Stamped, now_ns: int | None = None) -> bool:
        """Keep guidance's ``got`` (``name`` one of :data:`GUIDANCE_INPUTS`) for the state it
        belongs to; False (counted) when it is refused: stamped before the step already
        answered or before the newest one held (``<name>_out_of_order``), or, in lockstep, for
        no step this MPC can answer (``<name>_no_step``: off the ``Ts`` grid of the answered
        steps, or later than the clock by more than the tolerance).  A refused input is never
        kept, so no state waits for it."""
        if not self.admit(name, self._latest[name], got):
            return False
        stamp = got.stamp_ns
        if self.match_exact:
            last = self.last_stamp_ns
            if (last is not None and (stamp - last) % self.ts_ns) or \
                    (now_ns is not None and stamp > now_ns + self.future_tolerance_ns):
                self.rejected[f"{name}_no_step"] += 1
                self.last_problem = (f"rejected {name} stamped {stamp / NS_PER_S:.3f} s "
                                     "(no step this MPC can answer)")
                return False
            kept = self._by_step[name]
            kept[stamp] = got
            while len(kept) > STEPS_KEPT:
                del kept[min(kept)]
        self._latest[name] = got
        return True

    def waiting(self, stamp_ns: int) -> bool:
        """Lockstep: the state stamped ``stamp_ns`` must wait for guidance, because an input
        of some kind has come before but this step's has not yet (across topics DDS does not
        order guidance's messages and the state); following a trajectory, once anything came
        from guidance, for the step's reference path too (guidance sends it after the reference).
        Never for a step already answered (its repeat gets the same answer) nor outside lockstep.
        With ``guidance_expected`` (the node saw guidance's path publisher) the very first state
        waits for its path too: answered without it, the first command was the set-point's and
        the graph's run was no longer the direct run's."""
        if not self.match_exact or stamp_ns == self.last_stamp_ns:
            return False
        expected = [name for name in GUIDANCE_INPUTS if self.has_had(name)]
        if (expected or self.guidance_expected) and self.controller.settings.reference_mode == "trajectory" \
                and "reference_path" not in expected:
            expected.append("reference_path")  # guidance is there and sends one per step, after the reference
        return any(stamp_ns not in self._by_step[name] for name in expected)

    def has_had(self, name: str) -> bool:
        """Whether guidance's input ``name`` (corridor, speed_limit, reference_path) ever came."""
        return self._latest[name] is not None

    def inputs(self, nav: NavState, berth_psi_ned: float | None) -> MpcInput:
        """The step's input for ``nav`` from what guidance offered: in lockstep the inputs
        stamped with the state's own step (None when that step's did not come), else the
        latest of each (their age is judged at the step)."""
        if self.match_exact:
            stamp = nav.stamp_ns
            corridor, speed, path = (self._by_step[name].get(stamp) for name in GUIDANCE_INPUTS)
        else:
            corridor, speed, path = (self._latest[name] for name in GUIDANCE_INPUTS)
        return MpcInput(nav, corridor, speed, berth_psi_ned, path)

    def _forget_answered(self) -> None:
        """Lockstep: drop the inputs of steps before the one just answered."""
        last = self.last_stamp_ns
        for kept in self._by_step.values():
            for stamp in [s for s in kept if s < last]:
                del kept[stamp]

    def admit(self, name: str, held: Stamped | None, got: Stamped) -> bool:
        """Whether guidance's ``got`` (``corridor`` or ``speed_limit``) may replace ``held``: not
        when it is stamped before the one held or before the step already answered (counted as
        ``<name>_out_of_order``).  An old one kept would make a lockstep state wait for its step's
        input (a corridor stamped 0 stalled the loop, issue 18); refused, it is never waited on."""
        if (held is not None and got.stamp_ns < held.stamp_ns) or \
                (self.last_stamp_ns is not None and got.stamp_ns < self.last_stamp_ns):
            self.rejected[f"{name}_out_of_order"] += 1
            self.last_problem = (f"rejected {name} stamped {got.stamp_ns / NS_PER_S:.3f} s "
                                 "(older than the step answered)")
            return False
        return True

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
        self._streak(True, f"{reason}: {detail}")
        u = self._safe_u if self._bad_in_a_row == 1 else np.zeros(3)
        self.controller.reset(u)
        self._started = True
        return self._answer(MpcAnswer(stamp, self._guard(u), rejected=reason))

    def _guard(self, u: np.ndarray) -> np.ndarray:
        """Output guard: finite, and inside the thruster limits (astern included): a soft bound's
        slack or a garbage input must never become a command the thrusters cannot give."""
        if not np.isfinite(u).all():
            self.non_finite_outputs += 1
            return np.zeros(3)
        s = self.controller.settings
        if self._u_limits is None or self._u_limits[0] is not s:  # the settings' limits as Python floats
            self._u_limits = (s, np.asarray(s.u_min, dtype=float).tolist(), np.asarray(s.u_max, dtype=float).tolist())
        # np.clip's result for finite numbers, in Python floats (three numbers: a numpy call costs more)
        values = np.asarray(u, dtype=float).tolist()
        kept = [min(max(v, lo), hi) for v, lo, hi in zip(values, *self._u_limits[1:])]
        if kept != values:
            self.clipped_outputs += 1
        return np.array(kept)

    def _answer(self, answer: MpcAnswer) -> MpcAnswer:
        self.last_stamp_ns, self.last_answer = answer.stamp_ns, answer
        if self.match_exact:
            self._forget_answered()
        return answer

    def diagnostics(self) -> dict[str, str]:
        """Counters and the last solve, every number finite (output guard)."""
        values = {"steps": str(sum(self.status_counts.values())),
                  "rejected": str(sum(self.rejected.values())),
                  "fallbacks": str(self.status_counts["shifted"] + self.status_counts["zero"]),
                  "non_finite_outputs": str(self.non_finite_outputs),
                  "clipped_outputs": str(self.clipped_outputs)}
        values.update({f"rejected_{k}": str(v) for k, v in sorted(self.rejected.items())})
        values.update({f"status_{k}": str(v) for k, v in sorted(self.status_counts.items())})
        values["slack_max"] = f"{self.max_slack:.6g}"
        values["fallback_streak_max"] = str(self.fallback_streak_max)
        if self.fallback_streak_max:
            values["fallback_streak_why"] = self.fallback_why[:200]
        # every soft group's count, zero too (the report reads them)
        values.update({f"slack_steps_{k}": str(self.slack_counts[k]) for k in self.controller.slack_groups})
        values["hard_infeasible_steps"] = str(self.hard_infeasible)  # each re-solved soft
        values["hard_iteration_limit_steps"] = str(self.hard_iteration_limit)  # likewise
        values["soft_resolves"] = str(self.hard_infeasible + self.hard_iteration_limit)
        if self.last_need is not None:
            values.update({f"thrust_need_share_{d}": f"{v:.4f}" for d, v in zip("XYN", self.last_need.share)})
        if self.last_step is not None:
            s = self.last_step
            values.update({"status": s.status, "solver_status": s.solver_status, "iterations": str(s.iterations),
                           "solve_time_ms": f"{s.solve_time_s * 1e3:.4f}", "slack": f"{s.slack:.6g}"})
        kept, dropped = finite_diagnostics(values)
        if dropped:
            kept["non_finite_values_dropped"] = str(dropped)
        return kept
