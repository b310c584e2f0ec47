"""Which thrust commands the plant accepts, and what it applies when none is valid."""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from enum import StrEnum

import numpy as np


class Rejection(StrEnum):
    """Why a command was not integrated."""

    NON_FINITE = "non_finite"
    WRONG_FRAME = "wrong_frame"
    WRONG_STEP = "wrong_step"  # lockstep: stamped for a step that is not the current one
    STALE = "stale"  # realtime: older than command_max_age_s
    FUTURE = "future"  # realtime: stamped after the plant's clock


@dataclass
class CommandGate:
    """Checks each command and counts rejections by reason; never lets NaN through."""

    expected_frame: str
    rejected: Counter = field(default_factory=Counter)
    accepted: int = 0

    def check(self, frame_id: str, stamp_ns: int, values: np.ndarray, finite_extra: bool, *,
              step_ns: int | None = None, now_ns: int | None = None,
              max_age_ns: int | None = None) -> Rejection | None:
        """Return the reason to reject, or None to accept (and count it either way).

        Lockstep passes ``step_ns`` (the stamp must equal it); realtime passes
        ``now_ns`` and ``max_age_ns`` (the stamp must lie in [now - max_age, now]).
        """
        reason = self._reason(frame_id, stamp_ns, values, finite_extra, step_ns, now_ns, max_age_ns)
        if reason is None:
            self.accepted += 1
        else:
            self.rejected[reason] += 1
        return reason

    def _reason(self, frame_id, stamp_ns, values, finite_extra, step_ns, now_ns, max_age_ns):
        if not finite_extra or not all(math.isfinite(float(v)) for v in values):
            return Rejection.NON_FINITE
        if frame_id != self.expected_frame:
            return Rejection.WRONG_FRAME
        if step_ns is not None and stamp_ns != step_ns:
            return Rejection.WRONG_STEP
        if now_ns is not None:
            if stamp_ns > now_ns:
                return Rejection.FUTURE
            if max_age_ns is not None and now_ns - stamp_ns > max_age_ns:
                return Rejection.STALE
        return None


@dataclass
class CommandHold:
    """Zero-order hold of the last valid command, dropping to zero after a timeout.

    Times are sim-time nanoseconds.  Before any valid command the thrust is zero.
    """

    timeout_ns: int
    command: np.ndarray = field(default_factory=lambda: np.zeros(3))
    last_valid_ns: int | None = None
    timed_out: bool = False

    def accept(self, command: np.ndarray, now_ns: int) -> None:
        """Take a command that passed the gate."""
        self.command = np.asarray(command, dtype=float).copy()
        self.last_valid_ns = now_ns
        self.timed_out = False

    def current(self, now_ns: int) -> np.ndarray:
        """The command to apply at ``now_ns``: the held one, or zero once it is too old."""
        if self.last_valid_ns is None:
            return np.zeros(3)
        if now_ns - self.last_valid_ns >= self.timeout_ns:
            self.timed_out = True
            return np.zeros(3)
        return self.command.copy()
