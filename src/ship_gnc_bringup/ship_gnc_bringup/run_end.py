"""Where a graph run ends, decided in simulated time, as the direct simulator decides it.

``ship-gnc run`` learns what ends a run from two subscriptions whose messages arrive in no
fixed order: every step's ground truth (the hull judge, the time limit, the abort hold) and
guidance's latched mission state (docked, aborted: stamped with the step it was reached at).
A watcher that falls behind a lockstep graph (a loaded machine) takes the newest mission state
while hundreds of steps still wait in its ground-truth queue: a docked state stamped after the
time limit, or after a contact it has not judged yet.  :class:`RunEnd` orders the events by
their sim times, not by their arrival: the run ends at the first step at which the direct
simulator (``direct.DirectRun.step``) would end it, whatever arrived first.

Per step ``t`` the direct simulator judges the hull, ends on a contact or on ``t >=`` the
time limit, and only then lets guidance answer, which may reach docked (stamped ``t``) or end
the abort hold (``t - since >= hold``).  A docked state counts once every step up to its stamp
is judged; one stamped at or after the time limit never counts.

A docked state is only guidance's claim, on a topic another process can publish (issue 18: a
foreign "docked" ended a run docked 2.7 km from the berth).  The run's own judgement decides:
the run ends docked at the first step at or after the claim whose *ground truth* lies within
the berth's docking tolerance (:class:`BerthCheck`, the guidance criterion's position and
heading); a claim the truth does not bear out ends nothing (counted in ``unconfirmed_docked``).
The direct simulator applies the same rule (``direct.DirectRun.step``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from ship_gnc_run.outcome import ABORTED, DOCKED, TIME_LIMIT, BerthCheck, HullJudge, final_outcome

CONTACT = "contact"
HOLD_EPS_S = 1e-6  # sim seconds of rounding in the abort hold's comparison (as the direct run)
WITHIN_KEPT = 5000  # steps of ground truth remembered for a docked claim that arrives late


@dataclass
class RunEnd:
    """The end of one run: feed it every ground truth in order and every mission state."""

    judge: HullJudge
    time_limit_s: float
    abort_hold_s: float
    berth: BerthCheck | None = None  # None: guidance's docked state is taken as it is (no truth check)
    unconfirmed_docked: int = 0  # docked states the ground truth did not bear out
    within: dict = field(default_factory=dict)  # sim time -> the truth within the berth tolerance
    docked_at_s: float | None = None  # the stamp of a docked state reached before the time limit
    aborted_since_s: float | None = None
    aborted_reason: str | None = None
    last_truth_s: float | None = None
    kind: str | None = None  # what ended the run: contact, time limit, docked, aborted
    ended_at_s: float | None = None  # the sim time of the step it ended on

    @property
    def ended(self) -> bool:
        """True once the step that ends the run is known."""
        return self.kind is not None

    def mission(self, state: str, stamp_s: float, since_s: float | None = None, reason: str = "") -> None:
        """A mission state (contract 3), whenever it arrives."""
        if self.ended:
            return
        if state == DOCKED:
            if stamp_s < self.time_limit_s and self.docked_at_s is None:  # else the time limit came first
                self.docked_at_s = stamp_s
                if self.last_truth_s is not None and self.last_truth_s >= stamp_s:
                    self._confirm_judged()  # every step up to it judged, none ended the run
        elif state == ABORTED:
            self.aborted_since_s = stamp_s if since_s is None else since_s
            self.aborted_reason = reason
        else:
            self.aborted_since_s = self.aborted_reason = None

    def truth(self, t_s: float, x: float, y: float, yaw: float) -> None:
        """One step's ground truth (ENU pose), in step order."""
        if self.ended:
            return
        if self.berth is None and self.docked_at_s is not None and self.docked_at_s < t_s:
            self._end(DOCKED, self.docked_at_s)  # docked on an earlier step (its truth never came)
            return
        self.judge.step(t_s, x, y, yaw)
        self.last_truth_s = t_s
        if self.berth is not None:
            self._remember(t_s, x, y, yaw)
        if self.judge.touched:
            self._end(CONTACT, t_s)
        elif t_s >= self.time_limit_s:
            self._end(TIME_LIMIT, t_s)
        elif self.docked_at_s is not None and self.docked_at_s <= t_s:
            self._confirm_judged()  # guidance reached docked answering this step (or before)
        if not self.ended and self.aborted_since_s is not None and \
                t_s - self.aborted_since_s >= self.abort_hold_s - HOLD_EPS_S:
            self._end(ABORTED, t_s)

    def _remember(self, t_s: float, x: float, y: float, yaw: float) -> None:
        self.within[t_s] = self.berth.within(x, y, yaw)
        if len(self.within) > WITHIN_KEPT:
            del self.within[next(iter(self.within))]

    def _confirm_judged(self) -> None:
        """End docked at the first judged step at or after the claim whose truth is within the
        berth's tolerance; a claim none bears out is counted (once) and waited on."""
        if self.berth is None:
            self._end(DOCKED, self.docked_at_s)
            return
        for t_s in sorted(t for t in self.within if t >= self.docked_at_s):
            if self.within[t_s]:
                self._end(DOCKED, t_s)
                return
        if self.unconfirmed_docked == 0:
            self.unconfirmed_docked = 1

    def outcome(self) -> tuple[str, int]:
        """The outcome line and exit code of the ended run (``outcome.final_outcome``)."""
        return final_outcome(self.judge.contact if self.kind == CONTACT else None, self.kind == DOCKED,
                             aborted_reason=self.aborted_reason if self.kind == ABORTED else None)

    def _end(self, kind: str, t_s: float) -> None:
        self.kind, self.ended_at_s = kind, t_s


def missed_steps_warning(plant_values: dict[str, str], sim_end_s: float) -> str | None:
    """The warning a lockstep run prints when its plant missed a step before ``sim_end_s``
    (no command within ``lockstep_wait_timeout_s`` of wall time: it held the last one), from
    the plant's latest status values; None when it missed none.  Such a run is not the
    deterministic one (the direct run's twin): its docking time may differ, and is said so,
    by ``ship-gnc run`` and by the launch's supervisor alike."""
    try:
        first = float(plant_values.get("first_missed_step_s", "nan"))
        missed = float(plant_values.get("missed_steps", "0"))
        by = float(plant_values.get("sim_time_s", "0"))
    except ValueError:
        return None
    if not first <= sim_end_s:  # none missed (NaN), or only after the end
        return None
    return (f"warning: the plant missed the step at t = {first:.0f} s ({missed:.0f} missed by t = {by:.0f} s): "
            "no command within lockstep_wait_timeout_s of wall time, it held the last one; this lockstep run is "
            "not the deterministic one (a loaded machine?)")
