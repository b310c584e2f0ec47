"""Seeded fuzzing of every subscription of the running graph (bench/fuzz_inputs.py does 2000
per topic at 1 kHz against the 3 s target; here a small count): no node crashes, nothing
non-finite leaves any node, commands answer the plant's real steps again within the bound the
stamp rules allow, the ship's thrust stays within the vessel's limits, and no fuzzed message
ends the mission (one thrust need of 3x the limit had aborted it)."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest
from input_fuzz import (
    GENERATORS,
    INT32_MAX,
    NS,
    FuzzCampaign,
    non_finite_fields,
    start_fuzz_graph,
    thrust_excess,
    wild_stamp,
)

from ship_gnc_bringup.harness import Graph

EXPECTED_INPUTS = {"/ship/pose", "/ship/twist", "/ship/thrust", "/ship/thrust_cmd", "/guidance/reference",
                   "/navigation/state"}


def test_generators_reach_every_edge():
    rng = random.Random(0)
    stamps = [wild_stamp(rng, 500 * NS, 10 * NS) for _ in range(2000)]
    assert (500, 0) in stamps and (1500, 0) in stamps  # the current step and 1000 s ahead
    assert any(sec < 0 for sec, _ in stamps) and any(sec == INT32_MAX for sec, _ in stamps)
    assert any(nanosec >= NS for _, nanosec in stamps)
    poses = [GENERATORS["geometry_msgs/msg/PoseStamped"](rng, 500 * NS, 10 * NS) for _ in range(2000)]
    xs = [p.pose.position.x for p in poses]
    assert any(math.isnan(x) for x in xs) and any(math.isinf(x) for x in xs) and 1e308 in [abs(x) for x in xs]
    assert any(p.header.frame_id not in ("map",) for p in poses)
    assert sum(not non_finite_fields(p) for p in poses) > 200  # valid but for the stamp or one field


def test_checks_see_non_finite_and_out_of_limit_values():
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from geometry_msgs.msg import WrenchStamped

    diag = DiagnosticArray(status=[DiagnosticStatus(values=[KeyValue(key="distance_to_go_m", value="nan")])])
    assert non_finite_fields(diag) == ["status.0.values.0.distance_to_go_m"]
    limits = (np.array([-2e6, -1e6, -4e8]), np.array([4e6, 1e6, 4e8]))
    w = WrenchStamped()
    w.wrench.force.x = 4e6
    assert thrust_excess(w, limits) == 0.0
    w.wrench.force.y = 1.5e6  # FLU y = -sway: sway -1.5e6 against -1e6
    assert thrust_excess(w, limits) == pytest.approx(0.5)
    w.wrench.torque.z = math.nan
    assert thrust_excess(w, limits) == math.inf


def recovery_bound_s() -> float:
    """Wall seconds within which commands must answer real steps again after a case.

    What the stamp rules allow by design: a message stamped up to ``stamp_future_tolerance_s``
    ahead is accepted, and until sim time passes it every real step goes unanswered, each
    costing the plant its ``lockstep_wait_timeout_s``; plus 3 s (the target of the bench,
    which holds the 3 s itself).  A node that stalls for good (issue 11, item 1) never comes back.
    """
    from ship_gnc_common.stack_config import node_defaults

    plant = node_defaults("plant")
    steps = max(math.ceil(float(node_defaults(n)["stamp_future_tolerance_s"]) / float(plant["step_period_s"]))
                for n in ("navigation", "guidance", "mpc"))
    return steps * float(plant["lockstep_wait_timeout_s"]) + 3.0


@pytest.mark.graph
def test_fuzzing_every_subscription_leaves_the_graph_running_finite_and_within_limits():
    with Graph() as graph:
        limits = start_fuzz_graph(graph)
        campaign = FuzzCampaign(graph, limits, seed=11, count=150, rate_hz=1000.0, flow_timeout_s=recovery_bound_s())
        campaign.run()
    print()
    for result in campaign.results:
        print(result.line())
    totals = campaign.totals()
    print(f"totals {totals}; largest share over a thrust bound {campaign.max_excess}")
    assert not campaign.not_fuzzed, "a subscription without a message generator"
    assert {r.topic for r in campaign.results} >= EXPECTED_INPUTS
    assert totals["crashes"] == 0
    assert totals["non_finite_outputs"] == 0
    assert totals["stalls"] == 0
    assert totals["thrust_actual_outside_limits"] == 0
    assert totals["missions_ended"] == 0, [r.mission_ended for r in campaign.results if r.mission_ended]
