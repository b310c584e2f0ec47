"""The direct simulator: the graph's step objects in one process, identical to the graph."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gnc_testkit import scenario_copy, ship_gnc
from ship_gnc_bag.bag_read import read_bag
from ship_gnc_common.errors import ConfigError
from ship_gnc_run.outcome import exit_code
from ship_gnc_sim.direct import run_direct

# noise, a current and the estimator on; short enough for a test, long enough for two switches
HARD = """  navigation: {estimator.enabled: true}
"""
HARD_DISTURBANCES = ("disturbances: {}", "disturbances: {seed: 7, current: {speed_mps: 0.3, set_toward_deg: 60.0}, "
                     "noise: {enabled: true}}")
LIMIT = ("limits: {time_s: 6000.0}", "limits: {time_s: 2400.0}")  # two waypoint switches (1070 s, 1920 s)


def stamped(bag, topic, fields):
    rows = {}
    for _, _, m in read_bag(bag, topics={topic}):
        rows[m.header.stamp.sec * 10**9 + m.header.stamp.nanosec] = fields(m)
    return rows


def truth(m):
    p, q, v = m.pose.pose.position, m.pose.pose.orientation, m.twist.twist
    return (p.x, p.y, q.z, q.w, v.linear.x, v.linear.y, v.angular.z)


def command(m):
    return (m.wrench.force.x, m.wrench.force.y, m.wrench.torque.z)


def reference(m):
    return (m.pose.position.x, m.pose.position.y, m.pose.orientation.z, m.pose.orientation.w)


def scenario_file(tmp_path):
    path = scenario_copy(tmp_path, "south_harbour", replace=HARD_DISTURBANCES)
    text = path.read_text().replace(*LIMIT) + HARD
    path.write_text(text)
    return path


@pytest.mark.graph
def test_direct_and_lockstep_graph_give_the_same_run(tmp_path):
    scenario = scenario_file(tmp_path)
    graph = ship_gnc("run", str(scenario), "--out", str(tmp_path / "graph"), "--progress-period", "30")
    assert graph.returncode == 1 and "outcome: time limit" in graph.stdout, graph.stdout[-2000:] + graph.stderr
    direct = run_direct(scenario, bag_dir=tmp_path / "direct" / "bag")
    assert direct.outcome == "time limit" and direct.exit_code == 1 and direct.sim_s == 2400.0
    for topic, fields in (("/ship/ground_truth", truth), ("/ship/thrust_cmd", command),
                          ("/guidance/reference", reference)):
        a = stamped(tmp_path / "direct" / "bag", topic, fields)
        b = stamped(tmp_path / "graph" / "bag", topic, fields)
        common = sorted(set(a) & set(b))
        assert len(common) >= 100 and common == sorted(a)[:len(common)], topic  # the same steps, from t = 0
        x, y = np.array([a[k] for k in common]), np.array([b[k] for k in common])
        assert np.allclose(x, y, rtol=1e-9, atol=1e-9), (topic, float(np.max(np.abs(x - y))))
    log = (tmp_path / "graph" / "logs" / "guidance.log").read_text()
    graph_switches = [(float(t), int(i)) for t, i in re.findall(r"t = (\d+) s: waypoint (\d+)", log)]
    assert len(direct.trace.switches) >= 2
    # within the run: a lockstep graph may step on while it stops after the time limit
    assert [s for s in graph_switches if s[0] <= direct.sim_s] == direct.trace.switches
    # the same report from the same kind of bag
    assert direct.report["waypoint_switches"] == len(direct.trace.switches)


@pytest.mark.slow
def test_run_direct_docks_south_harbour_and_reports_without_a_bag():
    result = run_direct("south_harbour")
    assert result.outcome == "docked" and result.exit_code == 0
    rep = result.report
    assert rep["docked"] is True and rep["time_to_dock_s"] == result.sim_s
    assert rep["final_position_error_m"] < 5.0 and rep["min_hull_clearance_m"] > 0.0
    # the hull-aware route: the strait, the inner harbour, the approach point, the berth
    assert rep["waypoint_switches"] == 3 and result.wall_s > 0.0


def test_overrides_are_deep_merged_and_checked():
    result = run_direct("south_harbour", {"limits": {"time_s": 200.0}, "mpc": {"horizon_steps": 15}})
    assert result.outcome == "time limit" and result.sim_s == 200.0
    with pytest.raises(ConfigError, match="unknown section"):
        run_direct("south_harbour", {"weather": {}})
    with pytest.raises(ConfigError, match="scenario.mpc.no_such"):
        run_direct("south_harbour", {"mpc": {"no_such": 1.0}})


def test_a_plant_step_other_than_the_mpc_ts_is_refused_at_start_up():
    with pytest.raises(ConfigError, match=r"step_period_s.*1 s, but the MPC's sample_time_s is 10 s"):
        run_direct("south_harbour", {"plant": {"step_period_s": 1.0}})


def test_a_current_pushing_the_ship_onto_the_quay_is_a_collision_exit_4():
    result = run_direct("south_harbour", {
        # heading north: a start turned the other way would have to turn 180 deg 50 m off the quay,
        # which the hull-aware planner refuses
        "start": {"x_east_m": -1900.0, "y_north_m": 1850.0, "heading_nautical_deg": 0.0},
        "disturbances": {"current": {"speed_mps": 2.5, "set_toward_deg": 270.0}}, "limits": {"time_s": 600.0}})
    assert result.exit_code == 4 and result.outcome.startswith("collision: the hull touches")
    assert result.report["docked"] is False and result.report["min_hull_clearance_m"] == 0.0
    assert result.sim_s < 600.0  # the run ends on the step of the contact


@pytest.mark.graph
def test_the_graph_names_the_same_collision_at_the_same_step(tmp_path):
    """ship-gnc run judges every ground truth it receives against land and quays."""
    scenario = scenario_copy(tmp_path, "south_harbour", replace=(
        "start: {x_east_m: 150.0, y_north_m: -2200.0, heading_nautical_deg: 350.0}",
        # heading north: turned the other way it would have to turn 180 deg 50 m off the quay
        "start: {x_east_m: -1900.0, y_north_m: 1850.0, heading_nautical_deg: 0.0}"))
    scenario.write_text(scenario.read_text().replace(
        "disturbances: {}", "disturbances: {current: {speed_mps: 2.5, set_toward_deg: 270.0}}"))
    direct = run_direct(scenario)
    graph = ship_gnc("run", str(scenario), "--out", str(tmp_path / "graph"))
    assert direct.exit_code == graph.returncode == 4, graph.stdout[-2000:] + graph.stderr[-2000:]
    assert f"outcome: {direct.outcome};" in graph.stdout
    report = json.loads((tmp_path / "graph" / "report.json").read_text())
    assert report["docked"] is False


def test_an_override_error_names_the_scenario_file():
    with pytest.raises(ConfigError, match=r"south_harbour.yaml \(with overrides\)"):
        run_direct("south_harbour", {"start": {"x_east_m": -1940.0, "y_north_m": 1850.0,
                                               "heading_nautical_deg": 180.0}})


def test_the_planning_cache_is_keyed_by_what_planning_reads(tmp_path):
    from ship_gnc_run.stack import cached_defaults, cached_mission
    from ship_gnc_sim.direct import merged_scenario_file

    params = cached_defaults("guidance")
    base, _ = merged_scenario_file("south_harbour", {"disturbances": {"current": {"speed_mps": 0.2}}}, tmp_path)
    first = cached_mission(base, params)
    (tmp_path / "other").mkdir()
    moved, _ = merged_scenario_file("south_harbour", {"start": {"x_east_m": 300.0, "y_north_m": -2300.0,
                                                                "heading_nautical_deg": 350.0}}, tmp_path / "other")
    second = cached_mission(moved, params)
    assert second.route is not first.route and second.scenario.start != first.scenario.start
    again = cached_mission(base, params)
    assert again.route is first.route  # the same map, start, berth, vessel and parameters: planned once
    assert again.scenario.plant_overrides == {"current.speed_mps": 0.2}  # the case's own disturbances


@pytest.mark.slow
@settings(max_examples=5, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(current=st.floats(0.0, 1.5), toward=st.floats(0.0, 360.0), wind=st.floats(0.0, 15.0),
       wind_from=st.floats(0.0, 360.0), seed=st.integers(0, 2**16), noise=st.booleans())
def test_random_disturbances_give_a_consistent_finite_outcome(current, toward, wind, wind_from, seed, noise):
    result = run_direct("south_harbour", {
        "disturbances": {"seed": seed, "current": {"speed_mps": current, "set_toward_deg": toward},
                         "wind": {"speed_mps": wind, "from_deg": wind_from}, "noise": {"enabled": noise}},
        "limits": {"time_s": 800.0}})
    # 5: the thrust authority check (contract 6) held station short of the berth, naming the DOF
    assert result.exit_code in (0, 1, 4, 5) and exit_code(result.outcome) == result.exit_code
    if result.exit_code == 5:
        assert re.search(r"thrust authority: (surge|sway|yaw) needs", result.outcome), result.outcome
    rep = result.report
    assert rep["docked"] is (result.exit_code == 0)
    if result.exit_code == 4:
        assert rep["min_hull_clearance_m"] == 0.0
    else:
        assert rep["min_hull_clearance_m"] > 0.0
    numbers = [v for v in rep.values() if isinstance(v, float)]
    numbers += [x for v in rep.values() if isinstance(v, list) for x in v]
    assert all(np.isfinite(numbers)) and np.all(np.isfinite(np.array(result.trace.truth)))


@pytest.mark.graph
def test_ship_gnc_run_direct_writes_the_bag_report_and_figures(tmp_path):
    out = tmp_path / "run"
    result = ship_gnc("run", "south_harbour", "--direct", "--out", str(out))
    assert result.returncode == 0 and "outcome: docked;" in result.stdout, result.stdout[-2000:] + result.stderr
    report = json.loads((out / "report.json").read_text())
    assert report["docked"] is True and report["outcome"] == "docked" and report["waypoint_switches"] == 3
    assert (out / "bag" / "metadata.yaml").is_file() and (out / "trajectory.png").is_file()
    again = ship_gnc("run", "south_harbour", "--direct", "--out", str(out))
    assert again.returncode == 2 and "a bag is already there" in again.stderr


def test_noise_with_the_estimator_and_the_increment_observer_off_is_warned_about_before_the_run():
    import tempfile
    from pathlib import Path

    from ship_gnc_run.stack import stack_parameters, stack_warnings
    from ship_gnc_sim.direct import merged_scenario_file

    def warnings(overrides):
        with tempfile.TemporaryDirectory() as tmp:
            path, extra = merged_scenario_file("south_harbour", overrides, Path(tmp))
            return stack_warnings(stack_parameters(path, extra=extra))

    # the estimator is on by default (issue 17): the thesis's raw mode switches it off
    noisy = {"disturbances": {"noise": {"enabled": True}}, "navigation": {"estimator.enabled": False}}
    raw = {**noisy, "mpc": {"increment_observer.pose_gain": 1.0, "increment_observer.velocity_gain": 1.0}}
    assert any("estimator.enabled: true" in w for w in warnings(raw))
    assert not any("estimator" in w for w in warnings(noisy))  # the default observer filters the increments
    assert not any("estimator" in w for w in warnings({**raw, "navigation": {"estimator.enabled": True}}))
    assert not any("estimator" in w for w in warnings({}))


def test_osqp_with_the_corridor_rows_is_refused_before_the_run():
    """OSQP does not converge on the obstacle rows (bench/mpc_step.py): a stack that would feed
    it a corridor every step is refused in one line naming the parameter; without them it runs."""
    with pytest.raises(ConfigError, match=r"solver.*osqp with constraints.obstacle.enabled"):
        run_direct("south_harbour", {"mpc": {"solver": "osqp"}, "limits": {"time_s": 100.0}})
    result = run_direct("south_harbour", {"mpc": {"solver": "osqp", "constraints.obstacle.enabled": False},
                                          "limits": {"time_s": 100.0}})
    assert result.exit_code == 1  # the time limit: it ran


@pytest.mark.slow
def test_run_direct_runs_blas_on_one_thread_and_restores_it(monkeypatch):
    from threadpoolctl import threadpool_info, threadpool_limits

    import ship_gnc_sim.direct as direct

    def blas_threads() -> list[int]:
        return [pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"]

    seen = []
    run = direct.DirectSimulator.run

    def spy(self):
        seen.append(blas_threads())
        return run(self)

    monkeypatch.setattr(direct.DirectSimulator, "run", spy)
    with threadpool_limits(limits=2, user_api="blas"):  # as OpenBLAS starts on two cores
        assert blas_threads() and all(n == 2 for n in blas_threads())
        result = run_direct("open_water_step", {"limits": {"time_s": 60.0}})
        assert result.sim_s > 0.0
        assert seen and seen[0] and all(n == 1 for n in seen[0])
        assert all(n == 2 for n in blas_threads())  # restored after the run


@pytest.mark.slow
def test_guidance_checks_each_thrust_need_once_as_the_graph_delivers_it(monkeypatch):
    """The MPC node publishes mpc/thrust_need once per new need and guidance checks each
    message once; the direct loop hands guidance the same sequence (a need kept from long ago,
    checked again on a later leg, could abort a run the graph would not abort)."""
    from ship_guidance.guidance_step import GuidanceBlock

    stamps: list[int] = []
    original = GuidanceBlock.step_thrust_need

    def spy(self, need_frd, stamp_ns):
        stamps.append(stamp_ns)
        return original(self, need_frd, stamp_ns)

    monkeypatch.setattr(GuidanceBlock, "step_thrust_need", spy)
    result = run_direct("south_harbour", {"disturbances": {"current": {"speed_mps": 0.5, "set_toward_deg": 90.0}}})
    assert result.outcome == "docked"
    assert len(stamps) > 50  # the need is published on most steady steps
    assert all(b > a for a, b in zip(stamps, stamps[1:]))  # each need once, in order
