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
"""

from __future__ import annotations

from dataclasses import dataclass

from ship_gnc_run.outcome import ABORTED, DOCKED, TIME_LIMIT, HullJudge, final_outcome

CONTACT = "contact"
HOLD_EPS_S = 1e-6  # sim seconds of rounding in the abort hold's comparison (as the direct run)


@dataclass
class RunEnd:
    """The end of one run: feed it every ground truth in order and every mission state."""

    judge: HullJudge
    time_limit_s: float
    abort_hold_s: float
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
            if stamp_s < self.time_limit_s:  # else the run ended on the time limit first
                self.docked_at_s = stamp_s
                if self.last_truth_s is not None and self.last_truth_s >= stamp_s:
                    self._end(DOCKED, stamp_s)  # every step up to it judged, none ended the run
        elif state == ABORTED:
            self.aborted_since_s = stamp_s if since_s is None else since_s
            self.aborted_reason = reason
        else:
            self.aborted_since_s = self.aborted_reason = None

    def truth(self, t_s: float, x: float, y: float, yaw: float) -> None:
        """One step's ground truth (ENU pose), in step order."""
        if self.ended:
            return
        if self.docked_at_s is not None and self.docked_at_s < t_s:
            self._end(DOCKED, self.docked_at_s)  # docked on an earlier step (its truth never came)
            return
        self.judge.step(t_s, x, y, yaw)
        self.last_truth_s = t_s
        if self.judge.touched:
            self._end(CONTACT, t_s)
        elif t_s >= self.time_limit_s:
            self._end(TIME_LIMIT, t_s)
        elif self.docked_at_s is not None and self.docked_at_s <= t_s:
            self._end(DOCKED, self.docked_at_s)  # guidance reached docked answering this step
        elif self.aborted_since_s is not None and t_s - self.aborted_since_s >= self.abort_hold_s - HOLD_EPS_S:
            self._end(ABORTED, t_s)

    def outcome(self) -> tuple[str, int]:
        """The outcome line and exit code of the ended run (``outcome.final_outcome``)."""
        return final_outcome(self.judge.contact if self.kind == CONTACT else None, self.kind == DOCKED,
                             aborted_reason=self.aborted_reason if self.kind == ABORTED else None)

    def _end(self, kind: str, t_s: float) -> None:
        self.kind, self.ended_at_s = kind, t_s
