"""Benchmark: MPC step time per backend against cvxpy and do-mpc, measured in this run.

Two runs on the ferry: the step test to [50 m, 50 m, 50 deg] (200 steps) and a
docking-length run (300 steps, 3000 s) through a sequence of references 400 m apart.
Every QP of those runs is re-solved by:

* the controller with DAQP and with OSQP (MpcController.step: QP update + solve + u),
* the unconstrained gain (a matrix product: the floor),
* cvxpy, rebuilding the problem each step (Clarabel, interior point),
* do-mpc on the same model, cost and bounds (casadi + IPOPT), warm started.

It prints median / p99 / max per method, iterations, the ratio of each baseline to the
default backend, and the worst deviation of each first move from quadprog's exact one
(as a share of the rate bound).  Then the MPC *node* as a process: the step time from
the state callback's entry to the command's publish, read from its diagnostics.
Then the constrained QP (issue 9): every MPC step of a direct South Harbour docking with the
corridor's obstacle rows and the speed schedule's speed rows, re-solved by the controller
(DAQP and OSQP), checked against quadprog's exact solution of the same QP, against do-mpc on
the same states (its thrust-bound problem, the baseline of the ratio) and against the same
steps without the guidance rows (the unconstrained case).
Run: make bench  (or .venv/bin/python bench/mpc_step.py [--quick] [--constrained-only])
"""

from __future__ import annotations

import math
import os
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

from ship_gnc_model.vessel import load_vessel  # noqa: E402
from ship_gnc_sim.closed_loop import fixed_reference_loop  # noqa: E402
from ship_gnc_sim.experiments import STEP_REFERENCE, controller_settings  # noqa: E402
from ship_mpc.controller import MpcController  # noqa: E402
from ship_mpc.qp_backends import solve_exact  # noqa: E402

DEG = math.pi / 180.0


def lti_settings(vessel, **overrides):
    """The default controller on the thesis's vessel-parallel model with a set-point: the QP
    that cvxpy, do-mpc and quadprog are built for here (the turning prediction's QP changes
    every step, ship_mpc/rti_model.py)."""
    return controller_settings(vessel, prediction="parallel", reference_mode="setpoint", **overrides)


def record_run(vessel, references, steps_per_reference):
    """(state, eta_ref_b, u_prev, increments the QP saw) of every step of one closed loop.

    The increments are the controller's observer estimate (increment_observer): the QP of a
    step is built from it, not from the measured increments in ``state[:9]``; a replay that
    rebuilt the QP from the measured ones solved another problem than the controller (the
    1.6-2.0 rate bounds between its first moves and quadprog's, issue 17)."""
    from dataclasses import replace

    loop = fixed_reference_loop(vessel, lti_settings(vessel), references[0])
    mpc = loop.mpc.controller
    out = []
    for ref in references:
        loop.navigation.settings = replace(loop.navigation.settings, fixed_reference_ned=np.asarray(ref, dtype=float))
        for _ in range(steps_per_reference):
            u_prev = mpc.u_prev.copy()
            rec = loop.respond(loop.measure())
            nav = rec.answers[-1][1].nav
            obs = mpc.increments
            seen = nav.state[:9].copy() if obs is None or obs.passthrough else obs._estimate.copy()
            out.append((nav.state, nav.reference_b, u_prev, seen))
            loop.finish_step()
    return out


def time_controller(vessel, solver, samples):
    """Step times (s), iterations and first moves of MpcController with ``solver``."""
    mpc = MpcController(vessel, lti_settings(vessel, solver=solver))
    times, iters, moves = [], [], []
    for state, ref_b, u_prev, seen in samples:
        mpc.u_prev = u_prev.copy()
        if mpc.increments is not None:  # replay the run's observer estimate, so the QP is the run's
            mpc.increments.update = lambda measured, du, model=None, est=seen: est.copy()
            mpc.increments.passthrough = False
        start = time.perf_counter()
        step = mpc.step(state, ref_b)
        times.append(time.perf_counter() - start)
        iters.append(step.iterations)
        moves.append(step.u - u_prev)
    return np.array(times), np.array(iters), np.array(moves), mpc


def qp_vectors(mpc, samples):
    out = []
    for state, ref_b, u_prev, seen in samples:
        state = state.copy()
        state[:9] = seen
        x0 = mpc.initial_state(state)
        out.append((x0, mpc.qp.linear_term(x0, mpc.reference_vector(state, ref_b)), mpc.qp.row_upper(u_prev)))
    return out


def time_gain(mpc, vectors):
    gain = mpc.unconstrained_gain()
    times = []
    for x0, _, _ in vectors:
        vec = np.concatenate([x0, np.zeros(mpc.qp.f_r.shape[1])])
        start = time.perf_counter()
        _ = gain @ vec
        times.append(time.perf_counter() - start)
    return np.array(times)


def time_cvxpy(mpc, vectors, limit):
    import cvxpy as cp

    qp = mpc.qp
    finite_lo, finite_hi = np.isfinite(qp.box_lower), np.isfinite(qp.box_upper)
    times, moves = [], []
    for _, f, upper in vectors[:limit]:
        start = time.perf_counter()
        z = cp.Variable(qp.nz)
        cons = [qp.a @ z <= upper, z[finite_lo] >= qp.box_lower[finite_lo], z[finite_hi] <= qp.box_upper[finite_hi]]
        problem = cp.Problem(cp.Minimize(0.5 * cp.quad_form(z, cp.psd_wrap(qp.h)) + f @ z), cons)
        problem.solve(solver=cp.CLARABEL)
        times.append(time.perf_counter() - start)
        moves.append(qp.v_scale[:3] * z.value[:3])
    return np.array(times), np.array(moves)


def time_do_mpc(vessel, mpc, vectors, limit):
    """do-mpc on the same velocity-form model, cost and bounds, in deviation coordinates."""
    import casadi
    import do_mpc

    s = mpc.settings
    a, b, p = mpc.model.a, mpc.model.b, mpc.p_terminal
    nx = a.shape[0]
    q = mpc.model.c.T @ np.diag(s.q_output) @ mpc.model.c
    q[:9, :9] += np.diag(s.q_delta)
    model = do_mpc.model.Model("discrete")
    e = model.set_variable("_x", "e", shape=(nx, 1))
    u_abs = model.set_variable("_x", "u", shape=(3, 1))
    du = model.set_variable("_u", "du", shape=(3, 1))
    model.set_rhs("e", casadi.mtimes(casadi.DM(a), e) + casadi.mtimes(casadi.DM(b), du))
    model.set_rhs("u", u_abs + du)
    model.setup()
    controller = do_mpc.controller.MPC(model)
    controller.settings.n_horizon = s.horizon_steps
    controller.settings.t_step = s.sample_time_s
    controller.settings.store_full_solution = False
    controller.settings.supress_ipopt_output()
    # do-mpc's rterm weighs changes of the input; our input already is du, so its weight
    # goes into the stage cost
    lterm = casadi.mtimes([e.T, casadi.DM(q), e]) + casadi.mtimes([du.T, casadi.DM(np.diag(s.q_input)), du])
    controller.set_objective(lterm=lterm, mterm=casadi.mtimes([e.T, casadi.DM(p), e]))
    controller.bounds["lower", "_u", "du"] = -s.du_max
    controller.bounds["upper", "_u", "du"] = s.du_max
    bound = 0.5 * (s.u_max - s.u_min)
    controller.set_nl_cons("u_upper", (u_abs - s.u_max) / bound, ub=0.0, soft_constraint=True,
                           penalty_term_cons=s.slack_quadratic)
    controller.set_nl_cons("u_lower", (s.u_min - u_abs) / bound, ub=0.0, soft_constraint=True,
                           penalty_term_cons=s.slack_quadratic)
    controller.setup()
    ny = mpc.model.c.shape[0]
    times, moves = [], []
    for (x0, _, _), (state, ref_b, u_prev, *_) in zip(vectors[:limit], SAMPLES[:limit]):
        x_ref = np.concatenate([np.zeros(nx - ny), mpc.reference_vector(state, ref_b)])
        x_init = np.concatenate([x0 - x_ref, u_prev]).reshape(-1, 1)
        controller.x0 = x_init
        if not times:
            controller.set_initial_guess()
        start = time.perf_counter()
        du0 = controller.make_step(x_init)
        times.append(time.perf_counter() - start)
        moves.append(np.asarray(du0).ravel())
    return np.array(times), np.array(moves)


def stats(times):
    ms = np.asarray(times) * 1e3
    return f"median {np.median(ms):8.4f}  p99 {np.percentile(ms, 99):8.4f}  max {np.max(ms):8.4f} ms"


def node_step_times(backend: str, low_latency: bool = False, busy_poll_s: float = 0.02) -> dict[str, str]:
    """Run plant + navigation + MPC as processes; the MPC's own step-time diagnostics.

    ``low_latency``: the MPC's control thread alone on the last core (``executor_cpu_core``),
    busy polling ``busy_poll_s`` after each command; its middleware threads, the other
    processes and this one on the remaining cores - see README "Low latency".
    """
    from diagnostic_msgs.msg import DiagnosticArray
    from nav_msgs.msg import Odometry

    from ship_gnc_bringup.harness import Graph, NodeSpec
    from ship_gnc_common import ros_conversions as conv

    params = [REPO / "config" / "ship_gnc.yaml"]
    ref = {"reference.mode": "fixed", "reference.x_east_m": 50.0, "reference.y_north_m": 50.0,
           "reference.yaw_enu_deg": 40.0}
    cores = sorted(os.sched_getaffinity(0))
    own, rest = (cores[-1], tuple(cores[:-1])) if low_latency and len(cores) > 1 else (-1, ())
    mpc = {"solver": backend, "diagnostics_period_s": 0.1, "busy_poll_s": busy_poll_s if low_latency else 0.0,
           "executor_cpu_core": own}
    if backend == "osqp":
        # the node refuses OSQP with the corridor rows (ship_mpc/settings.py); this graph has no
        # guidance, so no corridor ever comes and no such row is built with either backend: turning
        # them off changes nothing that is solved, only lets the OSQP node start
        mpc["constraints.obstacle.enabled"] = False
    saved = os.sched_getaffinity(0)
    if rest:
        os.sched_setaffinity(0, rest)  # the probe too stays off the MPC's core
    try:
        with Graph() as graph:
            graph.start(NodeSpec("ship_plant", "plant_node", name="plant", params_files=params, cpu_affinity=rest,
                                 overrides={"lockstep_wait_for_subscribers": "ship/ground_truth"}))
            graph.start(NodeSpec("ship_navigation", "navigation_node", name="navigation", params_files=params,
                                 overrides=ref, cpu_affinity=rest))
            graph.start(NodeSpec("ship_mpc", "mpc_node", name="mpc", params_files=params, overrides=mpc))
            diags = graph.probe.record("/diagnostics", DiagnosticArray)
            truth = graph.probe.record("/ship/ground_truth", Odometry)
            graph.wait_until(lambda: bool(truth.messages), 60.0, "the first step")
            started = time.monotonic()
            graph.wait_until(lambda: conv.stamp_to_ns(truth.messages[-1].header.stamp) >= 3000e9, 120.0, "3000 s")
            wall = time.monotonic() - started

            def latest():
                return conv.latest_status_values(diags.messages, "mpc")
            graph.wait_until(lambda: int(latest().get("steps", "0")) >= 300, 30.0, "diagnostics of 300 steps")
            return {**latest(), "real_time_factor": f"{3000.0 / wall:.0f}"}
    finally:
        os.sched_setaffinity(0, saved)


def callback_after_idle(pauses_s=(0.0, 0.0005)) -> dict[str, float]:
    """The MPC node's state callback in this process, median ms: back to back, after each
    pause sleeping, and after each pause busy waiting.  Shows what an idle core costs."""
    import rclpy

    from ship_gnc_bringup.harness import DomainLease
    from ship_gnc_common import ros_conversions as conv
    from ship_gnc_common.nav_state import NavState
    from ship_mpc.mpc_node import MpcNode

    lease = DomainLease()
    rclpy.init(domain_id=lease.domain_id, args=[
        "--ros-args", "--params-file", str(REPO / "config" / "ship_gnc.yaml"),
        "-p", "use_sim_time:=false", "-p", "state_max_age_s:=3600.0"])
    # stamped in the hour before the node's wall clock, Ts apart (a physical state_max_age_s: issue 18's
    # ceiling refused the old 1e12 s 'never stale' with stamps from 1970)
    base_ns = (time.time_ns() // 10**10 - 310) * 10**10
    try:
        node = MpcNode()
        msgs = [conv.nav_state_to_msg(NavState(np.r_[np.zeros(9), -50.0 + 0.1 * k, -50.0, np.zeros(7)],
                                               np.array([50.0, 50.0, 0.7]), np.zeros(3), base_ns + (k + 1) * 10**10))
                for k in range(300)]
        out = {}
        for pause in pauses_s:
            for how in ("sleep", "busy") if pause else ("none",):
                node.step_times_s.clear()
                for msg in msgs:
                    node.block.last_stamp_ns = node.block.last_answer = None  # every message a new step
                    node._on_state(msg)
                    end = time.perf_counter() + pause
                    if how == "sleep":
                        time.sleep(pause)
                    while how == "busy" and time.perf_counter() < end:
                        pass
                out[f"{how} {pause * 1e3:g} ms"] = float(np.median(node.step_times_s)) * 1e3
        node.destroy_node()
        return out
    finally:
        rclpy.try_shutdown()
        lease.release()


SAMPLES: list = []
# CPU time of this thread per step (time.thread_time): on a shared machine the wall-clock p99
# of a sub-millisecond step is the scheduler's time slice (4-12 ms steps of 1 iteration, at
# different steps in every repetition), not the solver; both are printed
CPU_TIMES: dict[str, np.ndarray] = {}


def record_harbour_steps(overrides=None):
    """(state, eta_ref_b, u_prev, limits, previous plan) of every MPC step of a direct
    South Harbour docking, with the guidance rows (corridor and speed limit) it saw."""
    from ship_gnc_run.stack import stack_parameters
    from ship_gnc_sim.direct import DirectSimulator, merged_scenario_file

    with tempfile.TemporaryDirectory() as tmp:
        path, extra = merged_scenario_file("south_harbour", overrides or {}, Path(tmp))
        params = stack_parameters(path, extra=extra)
    sim = DirectSimulator(params, None)
    ctrl = sim.controller
    out = []
    solve = ctrl.step

    def recording(state, ref, limits=None, reference=None):
        row = [state.copy(), ref.copy(), ctrl.u_prev.copy(), limits,
               None if ctrl._plan_eta is None else ctrl._plan_eta.copy()]
        step = solve(state, ref, limits, reference)
        # the increments the QP started from (the increment observer's estimate of this step)
        observer = ctrl.increments
        row.append(state[:9].copy() if observer is None or observer.passthrough else observer._estimate.copy())
        out.append(tuple(row))
        return step

    ctrl.step = recording
    while not sim.step():
        pass
    return out, sim.outcome()[0]


def time_constrained(vessel, solver, samples, with_limits=True):
    """Step times, iterations, first moves and the controller, replaying ``samples``."""
    mpc = MpcController(vessel, lti_settings(vessel, solver=solver))
    times, iters, moves, qps, cpu = [], [], [], [], []
    for state, ref, u_prev, limits, plan_eta, increments in samples:
        mpc.u_prev, mpc._plan_eta = u_prev.copy(), plan_eta
        if mpc.increments is not None:  # replay the run's observer estimate, so the QP is the run's
            mpc.increments.update = lambda measured, du, model=None, est=increments: est.copy()
            mpc.increments.passthrough = False
        lim = limits if with_limits else None
        seen = state.copy()
        seen[:9] = increments  # the state the QP saw: measured levels, estimated increments
        upper, block = mpc._row_bounds(state, mpc._x0_of_state @ seen, lim)
        a = mpc.qp.a.copy()
        if block is not None:
            a[mpc.qp.group("obstacle").rows] = block
        f = mpc._f_of_state @ seen + mpc._f_of_ref @ ref + mpc.f_const
        qps.append((f, upper.copy(), a))
        mpc.u_prev = u_prev.copy()
        cpu0, start = time.thread_time(), time.perf_counter()
        step = mpc.step(state, ref, lim)
        times.append(time.perf_counter() - start)
        cpu.append(time.thread_time() - cpu0)
        iters.append(step.iterations)
        moves.append(step.u - u_prev)
    CPU_TIMES[solver if with_limits else f"{solver} free"] = np.array(cpu)
    return np.array(times), np.array(iters), np.array(moves), mpc, qps


def constrained_section(vessel, quick: bool) -> None:
    """Issue 9's QP targets: obstacle + speed rows, DAQP median/p99, ratio to do-mpc."""
    # the thesis's set-point on the parallel model: the QP the exact and do-mpc baselines are built for
    samples, outcome = record_harbour_steps({"mpc": {"prediction": "parallel", "reference_mode": "setpoint"}})
    print(f"== constrained QP: South Harbour direct docking ({len(samples)} steps, {outcome}), "
          f"corridor + speed rows, set-point and parallel prediction")
    results = {}
    for solver in ("daqp", "osqp"):
        times, iters, moves, mpc, qps = time_constrained(vessel, solver, samples)
        exact = []
        for f, upper, a in qps:
            try:
                exact.append(mpc.qp.v_scale[:3] * solve_exact(mpc.qp, f, upper, a)[:3])
            except ValueError:  # hard rows infeasible for quadprog's own tolerance: skip the step
                exact.append(np.full(3, np.nan))
        exact = np.array(exact)
        ok = np.all(np.isfinite(exact), axis=1)
        err = np.max(np.abs(moves[ok] - exact[ok]) / mpc.qp.v_scale[:3])
        results[solver] = times
        print(f"  MPC step, {solver:5}: {stats(times)}  iterations median {np.median(iters):.0f} max {np.max(iters)}"
              f"  first move vs exact {err:.1e} of the rate bound ({int(ok.sum())} steps)")
    free, _, _, mpc_free, _ = time_constrained(vessel, "daqp", samples, with_limits=False)
    print(f"  same steps without guidance rows, daqp: {stats(free)}")
    limit = 30 if quick else 100
    vectors = [(mpc_free.initial_state(st), None, None) for st, *_ in samples]
    SAMPLES[:] = [(st, ref, up) for st, ref, up, *_ in samples]
    dmpc, _ = time_do_mpc(vessel, mpc_free, vectors, limit)
    print(f"  do-mpc (IPOPT)     : {stats(dmpc)}  ({limit} steps, thrust bounds only)")
    default = np.median(results["daqp"])
    print(f"  ratio to constrained DAQP (median): do-mpc {np.median(dmpc) / default:.0f}x, "
          f"OSQP {np.median(results['osqp']) / default:.1f}x; "
          f"p99 DAQP {np.percentile(results['daqp'], 99) * 1e3:.3f} ms "
          f"(targets: median <= 0.3 ms, p99 <= 1.5 ms, do-mpc >= 30x)")
    for name, cpu in CPU_TIMES.items():
        print(f"  CPU time per step (thread_time), {name:9}: median {np.median(cpu) * 1e3:8.4f}  "
              f"p99 {np.percentile(cpu, 99) * 1e3:8.4f}  max {np.max(cpu) * 1e3:8.4f} ms")


def main() -> None:
    warnings.filterwarnings("ignore")
    quick = "--quick" in sys.argv
    vessel = load_vessel(REPO / "config" / "vessels" / "ropax_ferry.yaml")
    constrained_section(vessel, quick)
    if "--constrained-only" in sys.argv:
        return
    route = [np.array([400.0 * k, 150.0 * (k % 2), (20.0 * k) * DEG]) for k in range(1, 6)]
    runs = {"step test (200 steps)": record_run(vessel, [STEP_REFERENCE], 200),
            "docking-length (300 steps, 5 references)": record_run(vessel, route, 60)}
    for name, samples in runs.items():
        SAMPLES[:] = samples
        print(f"== {name}")
        results = {}
        for solver in ("daqp", "osqp"):
            times, iters, moves, mpc = time_controller(vessel, solver, samples)
            vectors = qp_vectors(mpc, samples)
            exact = np.array([mpc.qp.v_scale[:3] * solve_exact(mpc.qp, f, u)[:3] for _, f, u in vectors])
            err = np.max(np.abs(moves - exact) / mpc.qp.v_scale[:3])
            results[solver] = times
            print(f"  MPC step, {solver:5}: {stats(times)}  iterations median {np.median(iters):.0f} "
                  f"max {np.max(iters)}  first move vs exact {err:.1e} of the rate bound")
        gain = time_gain(mpc, vectors)
        print(f"  unconstrained gain : {stats(gain)}  (the floor)")
        limit = 30 if quick else 100
        cvx, cvx_moves = time_cvxpy(mpc, vectors, limit)
        print(f"  cvxpy rebuilt      : {stats(cvx)}  ({limit} steps)  first move vs exact "
              f"{np.max(np.abs(cvx_moves - exact[:limit]) / mpc.qp.v_scale[:3]):.1e}")
        dmpc, dmpc_moves = time_do_mpc(vessel, mpc, vectors, limit)
        print(f"  do-mpc (IPOPT)     : {stats(dmpc)}  ({limit} steps)  first move vs exact "
              f"{np.max(np.abs(dmpc_moves - exact[:limit]) / mpc.qp.v_scale[:3]):.1e}")
        default = np.median(results["daqp"])
        print(f"  ratio to DAQP (median): cvxpy {np.median(cvx) / default:.0f}x, "
              f"do-mpc {np.median(dmpc) / default:.0f}x, OSQP {np.median(results['osqp']) / default:.1f}x")
    print("== MPC node callback in this process (median ms), between calls: "
          + ", ".join(f"{k} {v:.3f}" for k, v in callback_after_idle().items()))
    for backend, low_latency in (("daqp", False), ("osqp", False), ("daqp", True)):
        d = node_step_times(backend, low_latency)
        how = "own core + busy poll" if low_latency else "default placement"
        print(f"== MPC node ({backend}, {how}), state callback entry to command publish, 300 steps: median "
              f"{d.get('step_time_median_ms')} p99 {d.get('step_time_p99_ms')} max {d.get('step_time_max_ms')} ms; "
              f"graph x{d['real_time_factor']} real time")

if __name__ == "__main__":
    main()
