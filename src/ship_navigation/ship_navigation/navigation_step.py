"""Navigation as one pure step object (no rclpy): the stamp synchroniser, the optional EKF
and the state generator (thesis 3.4).

For each step ``t_k`` the block collects pose, twist and thrust stamped ``t_k`` (and, with
``reference.mode: topic`` and ``match: exact``, the guidance reference stamped ``t_k``;
with ``match: latest`` the newest reference not after ``t_k``), then filters, builds the
augmented state and returns it with the odometry estimate.  Rules owned here:

* a pose with the stamp already answered returns the same output again (a lockstep
  repeat); a twist or thrust of that stamp is ignored;
* an input is rejected and counted (``<what>_<reason>``) when its stamp is outside the
  ``Time`` range, older than the last processed step, or newer than the clock by more than
  the tolerance, when it is not finite, or in the wrong frame; a rejected stamp never
  becomes the step;
* at most ``PENDING_LIMIT`` incomplete steps are kept (memory bound; oldest dropped);
* output guard: a state or estimate that is not finite is not returned (counted).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from ship_gnc_common.nav_state import NavState
from ship_gnc_common.param_specs import UNIT_CEILINGS
from ship_gnc_common.stamps import StampCheck, all_finite, finite_diagnostics
from ship_navigation.estimator import ShipEkf
from ship_navigation.settings import NavigationSettings
from ship_navigation.state_generator import StateGenerator, reference_in_vessel_frame

PENDING_LIMIT = 64  # steps kept while waiting for their other messages (memory bound)
# what a measurement or reference of a ship can be, per value (the parameters' physical
# ceilings, param_specs.UNIT_CEILINGS): positions within the map's coordinate limit, speeds
# 50 m/s, yaw rate 90 deg/s; headings any finite angle (wrapped).  A pose of 1e12 m or a surge
# of -1e300 m/s was accepted and integrated: the EKF overflowed and every later step was
# non-finite, so navigation fell silent for the rest of the run
_M, _MPS, _RATE = UNIT_CEILINGS["m"], UNIT_CEILINGS["m/s"], math.radians(UNIT_CEILINGS["deg/s"])
PHYSICAL_BOUNDS = {"pose": (_M, _M, math.inf), "reference": (_M, _M, math.inf), "twist": (_MPS, _MPS, _RATE)}


def _within(values: np.ndarray, bounds: tuple[float, float, float]) -> bool:
    v = np.asarray(values, dtype=float)
    return v.shape == (3,) and all(abs(float(x)) <= b for x, b in zip(v, bounds))


@dataclass(frozen=True, slots=True)
class StampedInput:
    """One measurement or reference: stamp, frame and its three values (NED / FRD)."""

    stamp_ns: int
    frame_id: str
    values: np.ndarray


@dataclass(frozen=True, slots=True)
class NavigationOutput:
    """``navigation/state`` and ``navigation/odom`` of one step."""

    nav: NavState
    eta: np.ndarray  # estimated (or measured) pose, NED
    nu: np.ndarray  # estimated (or measured) body velocity, FRD
    repeat: bool = False

    @property
    def stamp_ns(self) -> int:
        return self.nav.stamp_ns


@dataclass
class NavigationBlock:
    """Synchroniser + EKF + state generator behind one method per input stream."""

    settings: NavigationSettings
    ekf: ShipEkf | None
    future_tolerance_ns: int
    thrust_bound: np.ndarray | None = None  # |tau| per DOF above this is not a measurement: refused
    rejected: Counter = field(default_factory=Counter)
    steps: int = 0
    non_finite_outputs: int = 0

    def __post_init__(self) -> None:
        self.generator = StateGenerator()
        self._stamps = StampCheck(self.future_tolerance_ns)
        self._pending: dict[int, dict[str, np.ndarray]] = {}
        self._references: dict[int, np.ndarray] = {}
        self.last_stamp_ns: int | None = None
        self.last_output: NavigationOutput | None = None
        self._bound = None if self.thrust_bound is None else np.asarray(self.thrust_bound, dtype=float)
        self._bound_floats = None if self._bound is None or self._bound.shape != (3,) else self._bound.tolist()

    # --- inputs -------------------------------------------------------------------------
    def on_pose(self, m: StampedInput, now_ns: int | None) -> NavigationOutput | None:
        """Take ``ship/pose``; the step's output when this completed it (or a repeat)."""
        if m.stamp_ns == self.last_stamp_ns and self.last_output is not None:
            o = self.last_output
            return NavigationOutput(o.nav, o.eta, o.nu, repeat=True)
        if self._accept("pose", m, self.settings.map_frame, now_ns):
            return self._store(m.stamp_ns, "eta", m.values)
        return None

    def on_twist(self, m: StampedInput, now_ns: int | None) -> NavigationOutput | None:
        """Take ``ship/twist`` (FRD)."""
        if m.stamp_ns == self.last_stamp_ns:
            return None
        if self._accept("twist", m, self.settings.base_frame, now_ns):
            return self._store(m.stamp_ns, "nu", m.values)
        return None

    def on_thrust(self, m: StampedInput, now_ns: int | None) -> NavigationOutput | None:
        """Take ``ship/thrust`` (FRD)."""
        if m.stamp_ns == self.last_stamp_ns:
            return None
        if self._accept("thrust", m, self.settings.base_frame, now_ns):
            return self._store(m.stamp_ns, "tau", m.values)
        return None

    def on_reference(self, m: StampedInput, now_ns: int | None) -> NavigationOutput | None:
        """Take ``guidance/reference`` (NED pose)."""
        if not self._accept("reference", m, self.settings.map_frame, now_ns):
            return None
        self._references[m.stamp_ns] = m.values
        while len(self._references) > PENDING_LIMIT:
            del self._references[min(self._references)]
        return self._try_process()

    def _beyond_bound(self, tau: np.ndarray) -> bool:
        """Any ``|tau|`` above the thrust bound (three finite numbers compared in Python floats)."""
        if self._bound_floats is not None and isinstance(tau, np.ndarray) and tau.shape == (3,):
            return any(abs(v) > b for v, b in zip(tau.tolist(), self._bound_floats))
        return bool(np.any(np.abs(tau) > self._bound))

    def _accept(self, what: str, m: StampedInput, frame: str, now_ns: int | None) -> bool:
        reason = self._stamps.check(m.stamp_ns, self.last_stamp_ns, now_ns)
        if reason is None and not all_finite(m.values):
            reason = "non_finite"
        if reason is None and m.frame_id != frame:
            reason = "wrong_frame"
        if reason is None and what == "thrust" and self.thrust_bound is not None and self._beyond_bound(m.values):
            reason = "out_of_range"
        if reason is None and what in PHYSICAL_BOUNDS and not _within(m.values, PHYSICAL_BOUNDS[what]):
            reason = "out_of_range"  # finite but not a ship's: a 1e12 m pose made the EKF overflow for good
        if reason is None:
            return True
        self.rejected[f"{what}_{reason}"] += 1
        return False

    def _store(self, stamp: int, key: str, value: np.ndarray) -> NavigationOutput | None:
        self._pending.setdefault(stamp, {})[key] = value
        while len(self._pending) > PENDING_LIMIT:
            del self._pending[min(self._pending)]
        return self._try_process()

    def _reference_for(self, stamp: int) -> np.ndarray | None:
        if self.settings.reference_mode == "fixed":
            return self.settings.fixed_reference_ned
        if self.settings.reference_match == "exact":
            return self._references.get(stamp)
        older = [s for s in self._references if s <= stamp]
        return self._references[max(older)] if older else None

    # --- processing ---------------------------------------------------------------------
    def _try_process(self) -> NavigationOutput | None:
        for stamp in sorted(self._pending):
            sample = self._pending[stamp]
            eta_ref = self._reference_for(stamp)
            if len(sample) < 3 or eta_ref is None:
                continue
            out = self._process(stamp, sample["eta"], sample["nu"], sample["tau"], eta_ref)
            for old in [s for s in self._pending if s <= stamp]:
                del self._pending[old]
            for old in [s for s in self._references if s < stamp]:
                del self._references[old]
            return out
        return None

    def _process(self, stamp: int, eta: np.ndarray, nu: np.ndarray, tau: np.ndarray,
                 eta_ref: np.ndarray) -> NavigationOutput | None:
        if self.ekf is not None:
            eta, nu = self.ekf.update(stamp, eta, nu, tau)
        state = self.generator.update(stamp, eta, nu, tau)
        ref_b = reference_in_vessel_frame(eta_ref, eta)
        self.last_stamp_ns = stamp  # processed: older inputs are stale from now on
        if not all_finite(state, ref_b, eta, nu):  # output guard
            self.non_finite_outputs += 1
            self.last_output = None
            return None
        estimates = None if self.ekf is None else np.concatenate([self.ekf.current, self.ekf.bias])
        if estimates is not None and not all_finite(estimates):
            self.non_finite_outputs += 1
            self.last_output = None
            return None
        out = NavigationOutput(NavState(state, ref_b, np.asarray(eta, dtype=float), stamp, estimates), eta, nu)
        self.last_output = out
        self.steps += 1
        return out

    # --- outputs ------------------------------------------------------------------------
    @property
    def waiting_steps(self) -> int:
        """Steps with some but not all of their inputs."""
        return len(self._pending)

    def diagnostics(self) -> dict[str, str]:
        """Counters (and the EKF's bias), every number finite (output guard)."""
        rejected = sum(self.rejected.values())
        values = {"steps": str(self.steps), "rejected": str(rejected),
                  "estimator": "on" if self.ekf else "off", "waiting_steps": str(len(self._pending)),
                  "non_finite_outputs": str(self.non_finite_outputs)}
        values.update({f"rejected_{k}": str(v) for k, v in sorted(self.rejected.items())})
        if self.ekf is not None:
            b = self.ekf.bias
            values.update({"bias_north_n": f"{b[0]:.1f}", "bias_east_n": f"{b[1]:.1f}",
                           "bias_moment_nm": f"{b[2]:.1f}"})
            c = self.ekf.current
            values.update({"current_north_mps": f"{c[0]:.3f}", "current_east_mps": f"{c[1]:.3f}"})
            values.update({"estimator_gated": str(self.ekf.gated), "estimator_restarts": str(self.ekf.restarts),
                           "estimator_largest_fused_sigma": f"{self.ekf.largest_fused_sigma:.2f}"})
        kept, dropped = finite_diagnostics(values)
        if dropped:
            kept["non_finite_values_dropped"] = str(dropped)
        return kept


THRUST_MEASUREMENT_MARGIN = 1.5  # the plant saturates its thrust: a measurement past 1.5x the limit is garbage


def thrust_bound(min_force: np.ndarray, max_force: np.ndarray) -> np.ndarray:
    """The largest |tau| per DOF navigation accepts as a measured thrust (N, N, N*m)."""
    return THRUST_MEASUREMENT_MARGIN * np.maximum(np.abs(np.asarray(min_force, float)),
                                                  np.abs(np.asarray(max_force, float)))
