"""Fixed-gain observer of the velocity-form MPC's increments ``dx = x(k) - x(k-1)``. No ROS.

Why: the integral-action MPC (thesis 3.3) starts each prediction from measured increments,
and its model carries an increment through the whole horizon: ``d_nu`` persists as an
acceleration, ``d_eta`` as a velocity.  An increment of two noisy samples has sqrt(2) times
their noise; with the 0.5 m / 0.05 m/s of ``plant.noise`` the pose predicted 200 s ahead
is off by about 10 m from noise alone, and the MPC chatters between its rate bounds (in
``bench/safe_control.py``, estimator off, 8 of 9 noise seeds ran the hull onto the quay).
It is the derivative-kick of a PID, and has the same cure: filter the difference, here
with the model so that a commanded manoeuvre is not delayed.

Each step the increment is predicted from the last estimate and the command change the
ship was given, ``A dx^(k-1) + B du(k-1)`` (the 9-state thruster model, 2.37, that the
MPC predicts with), then corrected toward the measured one by a gain per element:
``dx^ = pred + L (dx_meas - pred)``, with one gain in (0, 1] for each group (pose,
velocity, thrust increments).  Gain 1 is the thesis (measured increments, unfiltered).
The model is block upper triangular (pose <- velocity <- thrust), so with one gain per
block ``(I - L) A`` keeps that shape, its eigenvalues are ``1 - g_pose`` and ``(1 - g)``
times the damped velocity and thrust modes, all inside the unit circle: an initial error
dies out geometrically, and when the measured increments are zero (steady state) so is the
estimate.  The tracked output ``y = eta`` is never filtered, so the integral action stays
offset-free.
"""

from __future__ import annotations

import numpy as np

INCREMENT_SIZE = 9  # [d_eta (3), d_nu (3), d_tau (3)]
WARM_START_STEPS = 2  # increments taken as measured after a (re)start


class IncrementObserver:
    """``update(dx_meas, du_applied) -> dx^`` with a constant gain per group."""

    def __init__(self, a: np.ndarray, b: np.ndarray, pose_gain: float, velocity_gain: float,
                 thrust_gain: float) -> None:
        if a.shape != (INCREMENT_SIZE, INCREMENT_SIZE) or b.shape != (INCREMENT_SIZE, 3):
            raise ValueError(f"increment observer: A must be 9x9 and B 9x3, got {a.shape} and {b.shape}")
        groups = (pose_gain, velocity_gain, thrust_gain)
        if not all(0.0 < g <= 1.0 for g in groups):
            raise ValueError(f"increment observer gains must lie in (0, 1], got {groups}")
        self.a, self.b = a, b
        self.gains = np.repeat(np.asarray(groups, dtype=float), 3)
        self.passthrough = all(g == 1.0 for g in groups)
        self._estimate = np.zeros(INCREMENT_SIZE)
        self._taken_as_measured = 0

    def reset(self) -> None:
        """Forget the estimate: the next increments are taken as measured (WARM_START_STEPS)."""
        self._estimate = np.zeros(INCREMENT_SIZE)
        self._taken_as_measured = 0

    def update(self, dx_meas: np.ndarray, du_applied: np.ndarray,
               model: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """The increment estimate of this step from the measured one and the command change
        ``u(k-1) - u(k-2)`` applied over the last step; ``model``: that step's ``(A, B)`` when
        it differs from the constant pair (the turning MPC's linearisation at the last step's
        velocity, ship_mpc.rti_model), None: the constant pair."""
        if self.passthrough:
            return dx_meas
        if self._taken_as_measured < WARM_START_STEPS:
            # the navigation block's first increment after a (re)start is zero (no history): a
            # filter started from it would take its time constant to learn the ship's motion
            self._taken_as_measured += 1
            self._estimate = np.array(dx_meas, dtype=float)
            return self._estimate.copy()
        # no turn of d_eta between the two steps' axes: d_eta is the step's displacement in the
        # axes of its end, which a steady turn leaves unchanged (turning the prediction by the
        # heading change doubled the error in a turn: src/ship_mpc/test/test_increment_observer.py)
        a, b = (self.a, self.b) if model is None else model
        pred = a @ self._estimate + b @ du_applied
        self._estimate = pred + self.gains * (dx_meas - pred)
        return self._estimate.copy()
