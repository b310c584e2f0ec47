"""``guidance/reference_path`` as the MPC's reference over its horizon. No ROS.

Guidance sends the intended poses at their own times (docs/interfaces.md, contract 8);
the MPC needs them at its own prediction times ``t_k + j Ts`` (j = 0..N) in the
vessel-parallel frame of step k.  Sampled by time, so a path from an earlier step (within
its age limit) still gives the poses of this step's horizon; past its last pose the last is
held (the berth).  Headings stay continuous over the horizon (a turn through 180 degrees is
not wrapped back), the first within half a turn of the ship's.
"""

from __future__ import annotations

import math

import numpy as np

from ship_gnc_common.frames import wrap_angle


def sample_path(times_s: np.ndarray, poses_ned: np.ndarray, origin_ned: np.ndarray, ts_s: float,
                steps: int) -> np.ndarray:
    """(steps + 1, 3) reference ``[x_b, y_b, psi_b]`` at ``j ts_s`` (j = 0..steps) from poses
    ``[N, E, psi]`` (n, 3) at ``times_s`` (n,) after the step's time.

    Raises ValueError for a path that is empty, not finite, not in increasing time order, or
    starting after the step (a path must say where the ship should be now)."""
    t = np.asarray(times_s, dtype=float)
    p = np.asarray(poses_ned, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or t.shape != (len(p),) or not len(p):
        raise ValueError("a reference path needs n poses [N, E, psi] with n times")
    if not (np.isfinite(t).all() and np.isfinite(p).all()):
        raise ValueError("reference path not finite")
    if len(t) > 1 and not np.all(np.diff(t) > 0.0):
        raise ValueError("reference path poses not in increasing time order")
    if t[0] > 1e-6:
        raise ValueError(f"reference path starts {t[0]:.3f} s after the step")
    psi = np.unwrap(p[:, 2])
    grid = ts_s * np.arange(steps + 1)
    north, east, heading = (np.interp(grid, t, col) for col in (p[:, 0], p[:, 1], psi))
    o_n, o_e, o_psi = (float(v) for v in origin_ned[:3])
    c, s = math.cos(o_psi), math.sin(o_psi)
    dn, de = north - o_n, east - o_e
    rel = heading - o_psi
    rel += wrap_angle(float(rel[0])) - float(rel[0])  # the first within half a turn, the rest continuous
    return np.column_stack([c * dn + s * de, -s * dn + c * de, rel])
