"""Stamp checks at both ends and the diagnostics guard (pure)."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ship_gnc_common.errors import ConfigError
from ship_gnc_common.stamps import (
    TIME_MAX_NS,
    StampCheck,
    all_finite,
    clamp_ns,
    clock_reading,
    finite_diagnostics,
    future_tolerance_ns,
    in_time_range,
    seconds_to_ns,
)

S = 1_000_000_000


@given(last=st.integers(0, TIME_MAX_NS), now=st.integers(0, TIME_MAX_NS), stamp=st.integers(-2**70, 2**70))
def test_the_check_accepts_exactly_the_window_between_the_last_step_and_now_plus_tolerance(last, now, stamp):
    reason = StampCheck(30 * S).check(stamp, last, now)
    if not 0 <= stamp <= TIME_MAX_NS:
        assert reason == "out_of_range"
    elif stamp < last:
        assert reason == "stale"
    elif stamp > now + 30 * S:
        assert reason == "future"
    else:
        assert reason is None


def test_without_a_last_step_or_a_clock_only_the_range_is_checked():
    check = StampCheck(S)
    assert check.check(5 * S, None, None) is None
    assert check.check(TIME_MAX_NS, None, None) is None
    assert check.check(TIME_MAX_NS + 1, None, None) == "out_of_range"
    assert in_time_range(0) and not in_time_range(-1)


def test_clock_at_zero_is_not_started_and_arithmetic_stays_in_range():
    assert clock_reading(0) is None and clock_reading(7) == 7
    assert clamp_ns(2**80) == TIME_MAX_NS and clamp_ns(-5) == 0
    assert seconds_to_ns(1e300) == TIME_MAX_NS and seconds_to_ns(-3.0) == 0 and seconds_to_ns(1.5) == 1_500_000_000
    with pytest.raises(ValueError):
        seconds_to_ns(math.nan)


@pytest.mark.parametrize("value", [0.0, -1.0, math.nan, math.inf, True, "30"])
def test_the_tolerance_parameter_is_refused_unless_a_positive_number(value):
    with pytest.raises(ConfigError, match="stamp_future_tolerance_s"):
        future_tolerance_ns({"stamp_future_tolerance_s": value}, "test")
    assert future_tolerance_ns({"stamp_future_tolerance_s": 2}, "test") == 2 * S


def test_the_diagnostics_guard_drops_non_finite_numbers_only():
    kept, dropped = finite_diagnostics({"a": "1.5", "b": "nan", "c": "inf", "d": "-Infinity", "e": "ok", "f": "true"})
    assert kept == {"a": "1.5", "e": "ok", "f": "true"} and dropped == 3


def test_all_finite_over_floats_sequences_and_arrays():
    import numpy as np

    assert all_finite(1.0, (2.0, 3.0), np.zeros(3), 1e308)
    assert not all_finite(np.array([0.0, math.inf]))
    assert not all_finite((0.0, math.nan))
    assert not all_finite(-math.inf)
