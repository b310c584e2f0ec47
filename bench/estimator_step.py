"""Benchmark: one EKF update (10 s step, 1 s prediction sub-steps, the stack's defaults) with the
process model compiled by numba (the direct simulator's) against the same functions run as
Python (the navigation node's), same run; both give the same bits (asserted here too).

Prints the median CPU time per update, split into prediction (mean + Jacobian + covariance)
and correction, for both paths, and the process model's two kernels alone.
Run:  .venv/bin/python bench/estimator_step.py [--updates N]
"""

from __future__ import annotations

import statistics
import sys
import time

import numpy as np
from threadpoolctl import threadpool_limits

from ship_gnc_common.stack_config import node_defaults
from ship_gnc_run.stack import cached_vessel
from ship_navigation.estimator import ShipEkf
from ship_navigation.settings import navigation_settings


def run(ekf: ShipEkf, inputs: list, clock=time.process_time) -> tuple[list[np.ndarray], dict[str, float]]:
    """The filter over ``inputs``; its estimates and the median CPU seconds of update, _predict, _jacobian."""
    times: dict[str, list[float]] = {"update": [], "_predict": [], "_jacobian": []}
    for name in ("_predict", "_jacobian"):
        inner = getattr(ekf, name)

        def timed(*a, inner=inner, name=name):
            t = clock()
            out = inner(*a)
            times[name].append(clock() - t)
            return out

        setattr(ekf, name, timed)
    out = []
    for stamp, eta, nu, tau in inputs:
        t = clock()
        out.append(np.concatenate(ekf.update(stamp, eta, nu, tau)))
        times["update"].append(clock() - t)
    return out, {k: statistics.median(v) for k, v in times.items() if v}


def main() -> None:
    updates = int(sys.argv[sys.argv.index("--updates") + 1]) if "--updates" in sys.argv else 400
    cfg = navigation_settings(node_defaults("navigation"), "navigation defaults")
    vessel = cached_vessel(cfg.vessel)
    rng = np.random.default_rng(0)
    inputs = []
    for k in range(updates):  # a slow turn with noisy measurements, 10 s apart
        t = 10.0 * k
        eta = np.array([3.0 * t, 0.5 * t, 0.002 * t]) + rng.normal(0.0, [0.5, 0.5, 0.01])
        nu = np.array([3.0, 0.2, 0.002]) + rng.normal(0.0, [0.05, 0.05, 0.001])
        inputs.append((int(t * 1e9), eta, nu, np.array([4e5, 2e4, 1e6]) + rng.normal(0.0, [1e4, 1e3, 1e5])))
    ShipEkf(vessel, cfg.estimator, compiled=True).update(0, *inputs[0][1:])  # kernels loaded
    with threadpool_limits(limits=1, user_api="blas"):
        compiled, t_c = run(ShipEkf(vessel, cfg.estimator, compiled=True), inputs)
        python, t_p = run(ShipEkf(vessel, cfg.estimator, compiled=False), inputs)
    same = all(np.array_equal(a, b) for a, b in zip(compiled, python))
    print(f"EKF update ({updates} updates, 10 s apart, integration_dt_s {cfg.estimator.integration_dt_s} s), "
          f"median CPU time; the two paths' estimates {'bit-identical' if same else 'DIFFER'}:")
    for name, t in (("compiled (direct simulator)", t_c), ("Python (navigation node)", t_p)):
        print(f"  {name:28s}: update {1e6 * t['update']:7.1f} us, prediction {1e6 * t['_predict']:7.1f} us "
              f"(Jacobian {1e6 * t['_jacobian']:6.1f} us), correction and the rest "
              f"{1e6 * (t['update'] - t['_predict']):6.1f} us")
    print(f"  compiled / Python: update {t_p['update'] / t_c['update']:.1f}x faster")
    if not same:
        sys.exit(1)


if __name__ == "__main__":
    main()
