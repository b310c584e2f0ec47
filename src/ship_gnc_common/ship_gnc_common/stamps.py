"""Input-stamp checks at both ends and output guards, shared by every step object (no rclpy).

A stamp is accepted as a step's time only when it is inside the ``builtin_interfaces/Time``
range, not older than the last step the block processed, and not newer than the block's
clock by more than a configured tolerance.  A rejected stamp is counted and never becomes
the reference time, so one message stamped 1000 s ahead cannot make every real message
after it "stale".  All stamp arithmetic here stays inside the ``Time`` range.
"""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ship_gnc_common.errors import ConfigError
from ship_gnc_common.param_specs import finite_number

NS_PER_S = 1_000_000_000
# builtin_interfaces/Time: int32 sec, uint32 nanosec < 1e9.  Sim time starts at 0, so the
# accepted range is [0, (2^31 - 1) s + 999999999 ns].
TIME_MIN_NS = 0
TIME_MAX_NS = (2**31 - 1) * NS_PER_S + NS_PER_S - 1
FUTURE_TOLERANCE_PARAM = "stamp_future_tolerance_s"

STALE = "stale"
FUTURE = "future"
OUT_OF_RANGE = "out_of_range"


def in_time_range(stamp_ns: int) -> bool:
    """True when ``stamp_ns`` fits a ``builtin_interfaces/Time`` (and is not negative)."""
    return TIME_MIN_NS <= stamp_ns <= TIME_MAX_NS


def clamp_ns(stamp_ns: int) -> int:
    """``stamp_ns`` clamped into the ``Time`` range (for derived times such as now + tolerance)."""
    return min(max(int(stamp_ns), TIME_MIN_NS), TIME_MAX_NS)


def clock_reading(now_ns: int) -> int | None:
    """A node clock's reading for the future-stamp check: None while it reads 0 (under
    ``use_sim_time`` before the first ``/clock``; ROS's "time not started"), so the first
    steps of a node that joins a running graph are not refused against a clock at zero."""
    return now_ns if now_ns > 0 else None


def seconds_to_ns(seconds: float) -> int:
    """Seconds to integer nanoseconds, clamped to the ``Time`` range (NaN refused)."""
    if math.isnan(seconds):
        raise ValueError("a time in seconds must not be NaN")
    return clamp_ns(round(min(max(seconds, 0.0), TIME_MAX_NS / NS_PER_S) * NS_PER_S))


@dataclass
class StampCheck:
    """The two-ended stamp test of one input stream family, with its counters.

    ``check`` returns None for an acceptable stamp, else the reason (``stale``, ``future``,
    ``out_of_range``).  The caller decides what becomes the last step: only accepted stamps.
    """

    future_tolerance_ns: int
    rejected: Counter = field(default_factory=Counter)

    def check(self, stamp_ns: int, last_ns: int | None, now_ns: int | None) -> str | None:
        """Why ``stamp_ns`` is not acceptable after ``last_ns`` at clock ``now_ns``, or None."""
        if not in_time_range(stamp_ns):
            return OUT_OF_RANGE
        if last_ns is not None and stamp_ns < last_ns:
            return STALE
        if now_ns is not None and stamp_ns > clamp_ns(now_ns) + self.future_tolerance_ns:
            return FUTURE
        return None


def future_tolerance_ns(params: Mapping[str, object], source: str) -> int:
    """The ``stamp_future_tolerance_s`` parameter as nanoseconds; ConfigError unless finite and > 0."""
    value = params.get(FUTURE_TOLERANCE_PARAM)
    if not finite_number(value) or value <= 0:
        raise ConfigError(source, FUTURE_TOLERANCE_PARAM, f"must be a number of seconds > 0, got {value!r}")
    return seconds_to_ns(float(value))


def finite_diagnostics(values: Mapping[str, str]) -> tuple[dict[str, str], int]:
    """The output guard for diagnostics: drop every value that reads as a non-finite number.

    Returns the kept values and how many were dropped (the caller publishes that count).
    """
    kept: dict[str, str] = {}
    dropped = 0
    for key, text in values.items():
        try:
            number = float(text)
        except (TypeError, ValueError):
            kept[key] = text
            continue
        if math.isfinite(number):
            kept[key] = text
        else:
            dropped += 1
    return kept, dropped


SMALL_ARRAY = 32  # float arrays up to this size are tested element by element (numpy's calls cost more)


def all_finite(*values) -> bool:
    """True when every number in the given floats / sequences / arrays is finite."""
    for v in values:
        if isinstance(v, np.ndarray):
            if v.dtype.kind == "f" and v.itemsize <= 8 and v.size <= SMALL_ARRAY:  # as Python floats exactly
                if not all(map(math.isfinite, v.tolist() if v.ndim == 1 else v.ravel().tolist())):
                    return False
            elif not np.isfinite(v).all():
                return False
        elif isinstance(v, int | float):
            if not math.isfinite(v):
                return False
        elif not all(map(math.isfinite, v)):
            return False
    return True
