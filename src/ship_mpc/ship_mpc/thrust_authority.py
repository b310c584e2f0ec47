"""Thrust authority: the thrust needed to hold the berth pose under the present disturbance.

**From the estimates** (the estimator on, the default; issue 17): the navigation state carries
the estimator's current and earth-fixed bias, and the need is the model's own balance at the
berth pose - berth heading, ``nu = 0`` - under them,
:func:`ship_gnc_model.dynamics.holding_thrust` (the current's damping and Munk moment at that
heading, the bias turned into the berth's axes; the wind is in the bias, as in the thesis's
model).  Nothing is filtered here (the estimator is the filter); one gate stays: the need is
updated only while the ship is slower over ground than ``saturated_max_speed_mps``, since
under way the model's own damping error reads as a disturbance.

**Without an estimator** (the thesis's raw mode) what follows is used, heuristics and all.
From the navigation state (the thrust the ship has, its velocity and acceleration) the
steady balance of the plant's model, ``M nu_dot + D nu_r + d(nu_r) = tau`` with
``nu_r = nu - nu_c`` (``d`` the quadratic damping), gives the relative water velocity
``nu_r`` and so the current ``nu_c = nu - nu_r``: the steady thrust the integral action
settles on, minus the modelled damping of the present velocity, seen as a current.  Wind
and a constant bias are lumped into that equivalent current (an approximation: the wind
force turns with the heading differently).  The current, low-passed in the earth frame
and updated only on steady steps (yaw rate and acceleration below thresholds: in a turn
the unmodelled Coriolis and centripetal forces would read as current), is turned into the
berth's body axes, and the thrust that holds the ship still there is
``tau_need = D (-nu_c_b) + d(-nu_c_b)`` (contract 6: ``mpc/thrust_need``).

``model: force`` (the default) reads the same balance the other way: the present velocity's
damping and inertia minus the thrust is a disturbance *force*, kept earth-fixed (the thesis's
bias ``b``; wind and current abeam on the route and at the berth alike) and turned into the
berth's axes.  Which is right depends on the disturbance, which one heading cannot tell:
a force read as a current is inflated by the anisotropic damping (the thesis bias, 1 MN
along the route, read as 3.8 m/s of current, needed 87 % of sway at the berth), a current
read as a force shrinks when the route runs along it.  No ROS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ship_gnc_common.frames import rotation_3dof
from ship_gnc_common.stamps import all_finite
from ship_gnc_model.dynamics import Environment, ShipModel, damping_force, holding_thrust, relative_velocity
from ship_gnc_model.vessel import Vessel

MODELS = ("current", "force")
SATURATED_SHARE = 0.999  # thrust at this share of a limit counts as saturated


@dataclass(frozen=True)
class ThrustNeed:
    """The need in the berth's body axes (FRD) and its share of the limit per DOF."""

    need: np.ndarray  # [X, Y, N]
    share: np.ndarray  # |need| / the limit on that side
    current_ned_mps: np.ndarray  # the filtered estimate: current [north, east] m/s, or force N (model force)
    estimated: bool = True  # False: no steady estimate yet, only the saturation rule speaks (zeros above)


class ThrustAuthority:
    """Filtered estimate, one :meth:`update` per control step."""

    def __init__(self, vessel: Vessel, u_min: np.ndarray, u_max: np.ndarray, sample_time_s: float,
                 time_constant_s: float, steady_yaw_rate_radps: float = math.radians(0.05),
                 steady_accel_mps2: float = 2e-3, min_samples: int = 10, saturated_steps: int = 0,
                 model: str = "current", saturated_moving: tuple[float, float] = (math.inf, math.inf),
                 saturated_max_speed_mps: float = math.inf,
                 saturated_max_heading_offset_rad: float = math.inf) -> None:
        if model not in MODELS:
            raise ValueError(f"thrust authority: model must be one of {MODELS}, got {model!r}")
        self.model = model
        if not (sample_time_s > 0.0 and time_constant_s >= 0.0):
            raise ValueError("thrust authority: sample time must be > 0 and the filter time constant >= 0")
        self.vessel = vessel
        self.u_min, self.u_max = np.asarray(u_min, dtype=float), np.asarray(u_max, dtype=float)
        self.ts = float(sample_time_s)
        self.alpha = self.ts / (time_constant_s + self.ts)
        self.steady_yaw_rate = float(steady_yaw_rate_radps)
        self.steady_accel = float(steady_accel_mps2)
        self.min_samples = int(min_samples)
        self.samples = 0
        self.current: np.ndarray | None = None
        # a DOF whose thrust stays at its limit this many steps needs at least the limit: the
        # ship is then not in the steady balance the estimate reads (it drifts), and the filter
        # would stop short of the need (0 disables)
        self.saturated_steps = int(saturated_steps)
        # a DOF at its limit that moves the ship its way faster than this (m/s surge and sway,
        # rad/s yaw) is manoeuvring, not losing to the sea: its steps do not count (inf: all count)
        self.saturated_moving = [float(saturated_moving[0]), float(saturated_moving[0]), float(saturated_moving[1])]
        # ... and only while the ship is slower than this over ground: under way, a DOF at its limit
        # is holding the track at that heading and speed (no crab angle), and the thrust it holds
        # says little about the berth heading (a wind abeam of the route may be ahead at the berth)
        self.saturated_max_speed = float(saturated_max_speed_mps)
        # ... and only while its axes lie within this of the berth's (either way round): the rule
        # turns the thrust it holds into the berth's axes, which a wind does not follow (its
        # force goes with the angle of attack), so a limit held across the berth's axes (in a
        # turn onto a wall berth) says nothing of what the berth needs
        self.saturated_max_heading_offset = float(saturated_max_heading_offset_rad)
        # per DOF, Python numbers (three of them: numpy's per-call cost would dominate)
        self._saturated = [0, 0, 0]
        self._held_sign = [1.0, 1.0, 1.0]  # the side of the limit a saturated DOF is held at
        self._tau: np.ndarray | None = None  # the latest thrust and heading (NED)
        self._psi = 0.0
        self._saturated_at = ((SATURATED_SHARE * self.u_max).tolist(), (SATURATED_SHARE * self.u_min).tolist())
        self._limits = (self.u_max.tolist(), (-self.u_min).tolist())  # _limit's two sides
        self._berth_turn: tuple[float, np.ndarray] | None = None  # (berth heading, R(psi)[:2, :2]^T)
        self._model = ShipModel(vessel)
        self._estimated_need: ThrustNeed | None = None  # from the estimates, the last slow step's

    def reset(self) -> None:
        """Forget the filter state."""
        self.current = None
        self.samples = 0
        self._saturated = [0, 0, 0]
        self._held_sign = [1.0, 1.0, 1.0]
        self._tau = None
        self._estimated_need = None

    def from_estimates(self, estimates: np.ndarray, berth_psi_ned: float) -> ThrustNeed | None:
        """The need at the berth pose under the estimator's current (N, E m/s) and bias (N, N,
        N*m): ``estimates`` (5,) as ``navigation/state`` carries them; None if not finite."""
        est = np.asarray(estimates, dtype=float)
        if est.shape != (5,) or not all_finite(est) or not math.isfinite(berth_psi_ned):
            return None
        env = Environment(current_ned_mps=(float(est[0]), float(est[1])),
                          bias_ned=(float(est[2]), float(est[3]), float(est[4])))
        need = holding_thrust(self._model, berth_psi_ned, env)
        return ThrustNeed(need, np.array(self._shares(need.tolist())), est.copy(), True)

    def update(self, state: np.ndarray, psi_ned: float, berth_psi_ned: float,
               estimates: np.ndarray | None = None) -> ThrustNeed | None:
        """Take this step's 18-element navigation state (vessel-parallel: ``nu`` at 12:15,
        ``tau`` at 15:18, ``d_nu`` at 3:6) and the ship's and the berth's headings (NED);
        with the estimator's ``estimates`` the need is :meth:`from_estimates` alone."""
        if estimates is not None:
            # trusted only while slow over ground: under way a model error in the damping (a model
            # off the plant by 20 %: 0.2 D(nu) at cruise) reads as a current or bias, which turned
            # into the berth's axes asked 86-92 % of sway at berths needing 80 % (South Harbour,
            # 0.75 m/s abeam): the need of the last slow step stands meanwhile
            nu = np.asarray(state, dtype=float)[12:14]
            if not math.hypot(float(nu[0]), float(nu[1])) <= self.saturated_max_speed:
                return self._estimated_need
            self._estimated_need = self.from_estimates(estimates, berth_psi_ned)
            return self._estimated_need
        state = np.asarray(state, dtype=float)
        if state.shape != (18,) or not all_finite(state) or not math.isfinite(psi_ned + berth_psi_ned):
            return None
        nu, tau, d_nu = state[12:15], state[15:18], state[3:6]
        hi, lo = self._saturated_at
        taus, nus = tau.tolist(), nu.tolist()
        # at the limit and held there or losing (not winning ground the thrust's way), while slow
        # and with the ship's axes near the berth's (either way round)
        offset = abs(math.remainder(float(psi_ned) - float(berth_psi_ned), math.pi))
        near_berth_pose = (math.hypot(nus[0], nus[1]) <= self.saturated_max_speed
                           and offset <= self.saturated_max_heading_offset)
        at_limit = [near_berth_pose and (t >= h or t <= low) and _sign(t) * v <= m
                    for t, h, low, v, m in zip(taus, hi, lo, nus, self.saturated_moving)]
        self._saturated = [n + 1 if a else 0 for n, a in zip(self._saturated, at_limit)]
        self._held_sign = [_sign(t) if a else held for t, a, held in zip(taus, at_limit, self._held_sign)]
        self._tau, self._psi = tau.copy(), float(psi_ned)
        accel = max(abs(float(d_nu[0])), abs(float(d_nu[1]))) / self.ts  # surge and sway
        if abs(float(nu[2])) > self.steady_yaw_rate or accel > self.steady_accel:
            return self.need(berth_psi_ned)  # not steady: the balance below would not hold
        force = tau - self.vessel.mass_matrix @ (d_nu / self.ts)
        if self.model == "force":  # the disturbance force on the ship, earth axes; its yaw moment
            dist = damping_force(self.vessel, nu) - force
            current = np.empty(3)
            current[:2] = rotation_3dof(psi_ned)[:2, :2] @ dist[:2]
            current[2] = dist[2]
        else:
            nu_c_body = nu - relative_velocity(self.vessel, force)
            current = rotation_3dof(psi_ned)[:2, :2] @ nu_c_body[:2]  # earth frame (NED)
        if self.current is None:
            self.current = current
        else:
            self.current = self.current + self.alpha * (current - self.current)
        self.samples += 1
        return self.need(berth_psi_ned)

    def need(self, berth_psi_ned: float) -> ThrustNeed | None:
        """The need at the berth heading for the filtered current (None before ``min_samples``
        steady steps); at least the whole authority while a DOF is held at its limit.

        A DOF at its limit for ``saturated_steps`` means the disturbance takes at least that
        limit: the need keeps its direction (the estimate's, or without one the present
        thrust's, turned from the ship's heading into the berth's) and is scaled up until its
        largest share is 1.  The saturation rule does not wait for steady steps: a ship that a
        cross current sets sideways with sway at its limit from the start never turns steadily
        enough for the balance to be read, and that is exactly when the sea is stronger than
        its thrusters."""
        held = [n >= self.saturated_steps for n in self._saturated] if self.saturated_steps > 0 else [False] * 3
        estimated = self.current is not None and self.samples >= self.min_samples
        if not estimated and (not any(held) or self._tau is None):
            return None
        if estimated:
            current = self.current.copy()
            c_b = self._berth_rotation_t(berth_psi_ned) @ current[:2]
            if self.model == "force":
                need = -np.array([c_b[0], c_b[1], current[2]])
            else:
                need = damping_force(self.vessel, -np.array([c_b[0], c_b[1], 0.0]))
        else:  # the thrust the ship holds against the sea with, seen from the berth heading
            current = np.zeros(3)
            turn = self._berth_rotation_t(berth_psi_ned) @ rotation_3dof(self._psi)[:2, :2]
            need = np.append(turn @ self._tau[:2], self._tau[2])
        if any(held):
            share = float(np.max(np.abs(need) / self._limit(need)))
            if share <= 0.0:
                signs = np.array(self._held_sign)
                need = np.where(held, signs * self._limit(signs), 0.0)
            elif share < 1.0:
                need = need / share  # a positive scale: every DOF keeps its side of the limit
        return ThrustNeed(need, np.array(self._shares(need.tolist())), current, estimated)

    def _berth_rotation_t(self, berth_psi_ned: float) -> np.ndarray:
        """``R(berth_psi)[:2, :2]^T``, kept while the berth heading is the same (it is per run)."""
        if self._berth_turn is None or self._berth_turn[0] != berth_psi_ned:
            self._berth_turn = (berth_psi_ned, rotation_3dof(berth_psi_ned)[:2, :2].T)
        return self._berth_turn[1]

    def _shares(self, need: list[float]) -> list[float]:
        """``|need| / _limit(need)`` per DOF, in Python floats (the same IEEE division)."""
        high, low = self._limits
        return [abs(v) / (h if v >= 0.0 else lo) for v, h, lo in zip(need, high, low)]

    def _limit(self, side: np.ndarray) -> np.ndarray:
        """The thrust limit per DOF on the side of ``side``'s sign (max for >= 0, |min| below)."""
        return np.where(side >= 0.0, self.u_max, -self.u_min)


def _sign(value: float) -> float:
    """``np.sign`` of a finite float (0.0 for either zero)."""
    return float((value > 0.0) - (value < 0.0))
