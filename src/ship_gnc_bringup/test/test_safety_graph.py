"""Issue 9 through the node processes: guidance publishes the corridor, the MPC publishes its
thrust need, guidance aborts on it, and ``ship-gnc run`` ends as the direct simulator does."""

from __future__ import annotations

import numpy as np
import pytest
from test_docking_run import PATIENT_PLANT, scenario_copy, ship_gnc

from ship_gnc_bag.bag_read import read_bag
from ship_gnc_sim.direct import run_direct

pytestmark = pytest.mark.graph  # node processes on a leased domain (not in `make test-pure`)

CROSS_CURRENT_1 = ("disturbances: {}", "disturbances: {current: {speed_mps: 1.0, set_toward_deg: 90.0}}")


def test_a_current_too_strong_for_the_thrusters_aborts_in_open_water_on_both_transports(tmp_path):
    scenario = scenario_copy(tmp_path, "south_harbour", replace=CROSS_CURRENT_1, extra=PATIENT_PLANT)
    graph = ship_gnc("run", str(scenario), "--out", str(tmp_path / "graph"), "--progress-period", "30")
    assert graph.returncode == 5 and "outcome: aborted: thrust authority: sway" in graph.stdout, \
        graph.stdout[-2000:] + graph.stderr
    direct = run_direct(scenario)
    assert direct.exit_code == 5 and direct.outcome.startswith("aborted: thrust authority: sway")
    wanted = {"/guidance/corridor", "/mpc/thrust_need", "/ship/ground_truth", "/guidance/mission_state"}
    messages = {t: [] for t in wanted}
    for topic, _, msg in read_bag(tmp_path / "graph" / "bag", topics=wanted):
        messages[topic].append(msg)
    truth = messages["/ship/ground_truth"]
    end_s = truth[-1].header.stamp.sec + 1e-9 * truth[-1].header.stamp.nanosec
    aborted = [m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in messages["/guidance/mission_state"]
               if any(st.message == "aborted" for st in m.status)]
    # the same loop on both transports: aborted at the same step; the direct run ends after
    # abort.hold_s of holding, the graph holds at least as long (it stops a few steps later,
    # as many as the plant takes while ship-gnc run notices: wall-clock latency, not judged here)
    assert aborted and aborted[0] == direct.sim_s - 600.0
    assert end_s >= direct.sim_s
    assert direct.report["min_hull_clearance_m"] >= 20.0
    assert len(messages["/guidance/corridor"]) >= 0.9 * len(truth)  # one per step
    assert all(len(m.polygon.points) >= 3 and m.header.frame_id == "map" for m in messages["/guidance/corridor"])
    needs = messages["/mpc/thrust_need"]
    assert needs and all(m.header.frame_id == "base_link" and np.isfinite(m.wrench.force.y) for m in needs)
