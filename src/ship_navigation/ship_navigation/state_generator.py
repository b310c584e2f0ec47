"""Frame transform and state generation for the MPC (thesis 3.4.1-3.4.2). No ROS.

Input per control step: pose ``eta_e = [N, E, psi]`` (NED), body velocity ``nu`` and
thruster force ``tau`` (FRD).  Output: the 18-element augmented state of the velocity-form
MPC (3.16), ``[d_eta_b, d_nu_b, d_tau_b, eta_b, nu_b, tau_b]``, in the vessel-parallel
frame of this step (origin at the ship, axes along its heading; thesis Fig. 3.5), so
``eta_b = 0``.

The differences are taken where the MPC's model (2.36)/(2.37) lives:

* ``d_eta_b = R(psi_k)^T (eta_e(k) - eta_e(k-1))``, the earth-frame displacement in the
  axes of step k (heading difference wrapped), since ``eta_p`` is the vessel-parallel pose;
* ``d_nu_b = nu(k) - nu(k-1)`` and ``d_tau_b = tau(k) - tau(k-1)`` in body axes: the
  plant publishes body velocities and body-fixed thruster forces, and their linear
  dynamics ``M nu_dot + D nu = tau``, ``T tau_dot + tau = u`` hold in body axes whatever
  the heading does, so no rotation belongs in these differences.

The thesis writes ``tf1 = R(psi)(z_e - o_b)`` (3.25) and ``tf2 = R(psi) v`` (3.26) with its
own sign of psi, and applies tf2 to earth-frame velocities; from earth to the
vessel-parallel frame the rotation is ``R(psi)^T``, used here for positions.  Thesis 3.4.2
lists ``d_tau_b(k) = tau_e(k)``: a slip, since every other delta is a difference and (3.15)
defines it as one; here it is the difference.
"""

from __future__ import annotations

import math

import numpy as np

from ship_gnc_common.frames import wrap_angle
from ship_gnc_common.nav_state import STATE_LABELS

STATE_SIZE = len(STATE_LABELS)


def earth_to_vessel_parallel(vec_xy: np.ndarray, psi_rad: float) -> np.ndarray:
    """``R(psi)^T`` applied to a horizontal NED vector: its components along bow and starboard."""
    c, s = math.cos(psi_rad), math.sin(psi_rad)
    return np.array([c * vec_xy[0] + s * vec_xy[1], -s * vec_xy[0] + c * vec_xy[1]])


def _float64(value: object) -> bool:
    """A float64 array of at least three numbers (whose arithmetic Python floats repeat exactly)."""
    return isinstance(value, np.ndarray) and value.dtype == np.float64 and value.ndim == 1 and len(value) >= 3


def reference_in_vessel_frame(eta_ref: np.ndarray, eta: np.ndarray) -> np.ndarray:
    """tf1 (3.25): a reference pose (NED) seen from the ship: ``[x_b, y_b, psi_b]``."""
    if _float64(eta_ref) and _float64(eta):  # the same arithmetic in Python floats (no numpy scalars)
        (rn, re, rpsi), (n, e, psi) = eta_ref[:3].tolist(), eta[:3].tolist()
        c, s = math.cos(psi), math.sin(psi)
        dn, de = rn - n, re - e
        return np.array([c * dn + s * de, -s * dn + c * de, wrap_angle(rpsi - psi)])
    xy = earth_to_vessel_parallel(np.asarray(eta_ref[:2]) - np.asarray(eta[:2]), float(eta[2]))
    return np.array([xy[0], xy[1], wrap_angle(float(eta_ref[2]) - float(eta[2]))])


class StateGenerator:
    """Keeps the previous sample and builds the augmented state each step.

    A repeated stamp (the plant re-publishing an unanswered lockstep step) returns the
    state already computed, leaving the history untouched.
    """

    def __init__(self) -> None:
        self._prev: tuple[list[float], list[float], list[float]] | None = None  # eta, nu, tau
        self._last_stamp: int | None = None
        self._last_state: np.ndarray | None = None

    def reset(self) -> None:
        """Forget the history (the next state has zero deltas)."""
        self.__init__()

    def update(self, stamp_ns: int, eta: np.ndarray, nu: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """The augmented state for the sample stamped ``stamp_ns``."""
        if stamp_ns == self._last_stamp and self._last_state is not None:
            return self._last_state.copy()
        # Python floats: 18 numbers, the same IEEE operations as the array form, fewer numpy calls
        eta, nu, tau = (np.asarray(v, dtype=float).tolist() for v in (eta, nu, tau))
        if self._prev is None:
            deltas = [0.0] * 9
        else:
            eta_p, nu_p, tau_p = self._prev
            psi = eta[2]
            c, s = math.cos(psi), math.sin(psi)
            dn, de = eta[0] - eta_p[0], eta[1] - eta_p[1]  # earth_to_vessel_parallel's arithmetic
            deltas = [c * dn + s * de, -s * dn + c * de, wrap_angle(psi - eta_p[2])]
            deltas += [a - b for a, b in zip(nu, nu_p)] + [a - b for a, b in zip(tau, tau_p)]
        state = np.array(deltas + [0.0, 0.0, 0.0] + nu + tau)
        self._prev = (eta, nu, tau)
        self._last_stamp, self._last_state = stamp_ns, state
        return state.copy()
