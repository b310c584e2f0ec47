"""Layout of ``navigation/state`` (std_msgs/Float64MultiArray), shared by navigation and MPC.

Float64MultiArray has no header, so the message carries, in this order and each named in
``layout.dim[i].label``: the 18-element augmented state (thesis 3.4.2), the reference pose in
the vessel-parallel frame (tf1, 3.25), the frame's origin (the ship's pose, NED) so the MPC
can draw its prediction in ``map``, the estimator's disturbance estimates (a flag, then the
current [north, east] m/s and the earth-fixed bias [N, N, N*m]; flag 0 and zeros with the
estimator off: the MPC's thrust need at the berth is computed from them, issue 17) and the
step's stamp as seconds and nanoseconds (both exact in float64).  A message of the 26-element
layout before the estimates (an older bag) decodes with no estimates.  No rclpy here;
ros_conversions builds the message.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

STATE_LABELS = (
    "d_x_b_m", "d_y_b_m", "d_psi_b_rad", "d_u_mps", "d_v_mps", "d_r_radps",
    "d_tau_x_n", "d_tau_y_n", "d_tau_n_nm",
    "x_b_m", "y_b_m", "psi_b_rad", "u_mps", "v_mps", "r_radps", "tau_x_n", "tau_y_n", "tau_n_nm",
)
REFERENCE_LABELS = ("ref_x_b_m", "ref_y_b_m", "ref_psi_b_rad")
ORIGIN_LABELS = ("origin_north_m", "origin_east_m", "origin_psi_rad")
ESTIMATE_LABELS = ("estimates_valid", "est_current_north_mps", "est_current_east_mps", "est_bias_north_n",
                   "est_bias_east_n", "est_bias_moment_nm")
STAMP_LABELS = ("stamp_sec", "stamp_nanosec")
LABELS = STATE_LABELS + REFERENCE_LABELS + ORIGIN_LABELS + ESTIMATE_LABELS + STAMP_LABELS
SIZE = len(LABELS)
LEGACY_LABELS = STATE_LABELS + REFERENCE_LABELS + ORIGIN_LABELS + STAMP_LABELS  # before the estimates
ESTIMATES = 5
NS_PER_S = 1_000_000_000


@dataclass(frozen=True, slots=True)
class NavState:
    """One decoded ``navigation/state`` message."""

    state: np.ndarray  # (18,)
    reference_b: np.ndarray  # (3,)
    origin_ned: np.ndarray  # (3,)
    stamp_ns: int
    estimates: np.ndarray | None = None  # (5,) current N, E (m/s), bias N, E (N), moment (N*m); None: no estimator


def pack(nav: NavState) -> list[float]:
    """The message's ``data`` for ``nav``."""
    sec, nanosec = divmod(int(nav.stamp_ns), NS_PER_S)
    estimates = [0.0] * (ESTIMATES + 1) if nav.estimates is None else [1.0, *map(float, nav.estimates)]
    return [*map(float, nav.state), *map(float, nav.reference_b), *map(float, nav.origin_ned), *estimates,
            float(sec), float(nanosec)]


def unpack(data: Sequence[float] | np.ndarray, labels: list[str] | None = None) -> NavState:
    """Decode ``data``; with ``labels`` (from the layout) they must match :data:`LABELS`."""
    values = np.array(data, dtype=float)  # one copy (from a buffer such as array.array: no loop)
    legacy = values.shape == (len(LEGACY_LABELS),)
    if labels is not None and tuple(labels) != (LEGACY_LABELS if legacy else LABELS):
        raise ValueError("navigation/state layout labels do not match ship_gnc_common.nav_state.LABELS")
    if values.shape != (SIZE,) and not legacy:
        raise ValueError(f"navigation/state must have {SIZE} elements, got {values.shape}")
    sec, nanosec = float(values[-2]), float(values[-1])
    if not (math.isfinite(sec) and math.isfinite(nanosec)) or sec < 0 or not 0 <= nanosec < NS_PER_S:
        raise ValueError("navigation/state carries an invalid stamp")
    estimates = None
    if not legacy:
        flag, est = float(values[24]), values[25:25 + ESTIMATES]
        if flag not in (0.0, 1.0) or not math.isfinite(float(est.sum())):
            raise ValueError("navigation/state carries an invalid estimates flag or non-finite estimates")
        estimates = est if flag == 1.0 else None
    # views into the fresh copy: nothing else holds ``values``
    return NavState(values[:18], values[18:21], values[21:24], int(sec) * NS_PER_S + int(nanosec), estimates)
