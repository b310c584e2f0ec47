"""Navigation's step object without ROS: the synchroniser and every per-step rule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gnc_testkit import CONFIG
from ship_gnc_common.stack_config import node_defaults
from ship_gnc_common.stamps import TIME_MAX_NS
from ship_navigation.navigation_step import PENDING_LIMIT, NavigationBlock, StampedInput
from ship_navigation.settings import navigation_settings

S = 1_000_000_000
TOL = 30 * S


def block_with(**overrides):
    params = {**node_defaults("navigation", CONFIG / "ship_gnc.yaml"), **overrides}
    return NavigationBlock(navigation_settings(params, "test"), None, TOL)


def feed(block, stamp, eta=(10.0, 20.0, 0.3), nu=(1.0, 0.0, 0.0), tau=(1e5, 0.0, 0.0), ref=(100.0, 20.0, 0.3),
         now=None):
    now = stamp if now is None else now
    outs = [block.on_reference(StampedInput(stamp, "map", np.array(ref)), now),
            block.on_pose(StampedInput(stamp, "map", np.array(eta)), now),
            block.on_twist(StampedInput(stamp, "base_link", np.array(nu)), now),
            block.on_thrust(StampedInput(stamp, "base_link", np.array(tau)), now)]
    return [o for o in outs if o is not None]


def test_a_step_is_produced_once_all_four_inputs_of_its_stamp_are_in():
    block = block_with()
    outs = feed(block, 0)
    assert len(outs) == 1 and outs[0].stamp_ns == 0
    assert np.allclose(outs[0].nav.reference_b[:2], [90.0 * math.cos(0.3), -90.0 * math.sin(0.3)])
    # the inputs in any order give the same step
    other = block_with()
    other.on_thrust(StampedInput(0, "base_link", np.array([1e5, 0.0, 0.0])), 0)
    other.on_twist(StampedInput(0, "base_link", np.array([1.0, 0.0, 0.0])), 0)
    other.on_pose(StampedInput(0, "map", np.array([10.0, 20.0, 0.3])), 0)
    out = other.on_reference(StampedInput(0, "map", np.array([100.0, 20.0, 0.3])), 0)
    assert np.array_equal(out.nav.state, outs[0].nav.state)


def test_a_repeated_pose_returns_the_same_output_and_twist_thrust_of_it_are_ignored():
    block = block_with()
    first = feed(block, 0)[0]
    again = block.on_pose(StampedInput(0, "map", np.array([99.0, 0.0, 0.0])), 0)
    assert again.repeat and np.array_equal(again.nav.state, first.nav.state)
    assert block.on_twist(StampedInput(0, "base_link", np.zeros(3)), 0) is None
    assert block.steps == 1


def test_future_stale_and_out_of_range_stamps_are_rejected_and_the_next_real_step_goes_on():
    block = block_with()
    feed(block, 10 * S)
    assert feed(block, 1000 * S, now=20 * S) == []  # 980 s ahead of the clock: all four refused
    assert block.rejected["pose_future"] == 1 and block.rejected["reference_future"] == 1
    assert feed(block, 5 * S, now=20 * S) == []
    assert block.rejected["pose_stale"] == 1
    assert block.on_pose(StampedInput(TIME_MAX_NS + 1, "map", np.zeros(3)), 20 * S) is None
    assert block.rejected["pose_out_of_range"] == 1
    outs = feed(block, 20 * S)
    assert len(outs) == 1 and outs[0].stamp_ns == 20 * S


def test_non_finite_and_wrong_frame_inputs_are_rejected_and_never_used():
    block = block_with()
    assert block.on_pose(StampedInput(0, "map", np.array([math.nan, 0.0, 0.0])), 0) is None
    assert block.on_twist(StampedInput(0, "map", np.zeros(3)), 0) is None
    assert block.on_thrust(StampedInput(0, "base_link", np.array([math.inf, 0, 0])), 0) is None
    assert dict(block.rejected) == {"pose_non_finite": 1, "twist_wrong_frame": 1, "thrust_non_finite": 1}
    assert block.steps == 0


def test_latest_match_uses_the_newest_reference_not_after_the_step():
    block = block_with(**{"reference.match": "latest"})
    block.on_reference(StampedInput(0, "map", np.array([50.0, 0.0, 0.0])), 0)
    block.on_reference(StampedInput(20 * S, "map", np.array([500.0, 0.0, 0.0])), 10 * S)
    outs = feed(block, 10 * S, ref=(900.0, 0.0, 0.0))  # this step's own reference comes first: used
    assert outs[0].stamp_ns == 10 * S
    assert outs[0].nav.reference_b[0] == pytest.approx((900.0 - 10.0) * math.cos(0.3) + (0.0 - 20.0) * math.sin(0.3))


def test_incomplete_steps_are_bounded_in_memory():
    block = block_with()
    for k in range(3 * PENDING_LIMIT):
        block.on_pose(StampedInput(k * S, "map", np.zeros(3)), k * S)
    assert block.waiting_steps == PENDING_LIMIT


def test_a_huge_state_is_refused_at_the_input_not_published():
    """A finite pose of 1.7e308 m overflowed inside (the output guard caught it); it is now
    refused as no ship's position before it is integrated."""
    block = block_with()
    feed(block, 0, eta=(0.0, 0.0, 0.0))
    outs = feed(block, 10 * S, eta=(1.7e308, 1.7e308, 0.3))
    assert outs == [] and block.rejected["pose_out_of_range"] == 1 and block.non_finite_outputs == 0
    assert all(math.isfinite(float(v)) for k, v in block.diagnostics().items() if k != "estimator")


def test_a_measured_thrust_past_what_the_thrusters_can_give_is_refused_and_the_next_step_goes_on():
    from ship_navigation.navigation_step import thrust_bound

    bound = thrust_bound(np.array([-4e6, -1e6, -4e8]), np.array([4e6, 1e6, 4e8]))
    assert np.array_equal(bound, [6e6, 1.5e6, 6e8])
    params = {**node_defaults("navigation", CONFIG / "ship_gnc.yaml")}
    block = NavigationBlock(navigation_settings(params, "test"), None, TOL, bound)
    assert feed(block, 0, tau=(-8e305, 0.0, 0.0)) == []  # finite, but no thruster gives it
    assert block.rejected["thrust_out_of_range"] == 1
    outs = feed(block, 0)  # the real thrust of the same step completes it
    assert len(outs) == 1 and np.all(np.abs(outs[0].nav.state) < 1e7)
    assert len(feed(block, 10 * S, tau=(5.9e6, 0.0, 0.0))) == 1  # inside the margin: a measurement


@pytest.mark.parametrize(("stream", "values"), [
    ("pose", (10.0, 1e12, 0.3)), ("pose", (1e300, 20.0, 0.3)), ("twist", (-1e300, 0.0, 0.0)),
    ("twist", (60.0, 0.0, 0.0)), ("twist", (1.0, 0.0, 10.0)), ("reference", (1e12, 20.0, 0.3)),
])
def test_a_finite_value_no_ship_can_have_is_refused_and_the_estimator_keeps_going(ferry, stream, values):
    """Found by the seeded topic attacks (docs/safety.md): a pose of 1e12 m or a surge of
    -1e300 m/s was accepted, the EKF overflowed, and every later step was non-finite (the
    node silent for the rest of the run).  Now refused and counted; the next steps come."""
    from ship_navigation.estimator import ShipEkf

    params = node_defaults("navigation", CONFIG / "ship_gnc.yaml")
    cfg = navigation_settings(params, "test")
    block = NavigationBlock(cfg, ShipEkf(ferry, cfg.estimator), TOL)
    assert feed(block, 0)
    hostile = {"pose": ("on_pose", "map"), "twist": ("on_twist", "base_link"), "reference": ("on_reference", "map")}
    method, frame = hostile[stream]
    assert getattr(block, method)(StampedInput(10 * S, frame, np.array(values)), 10 * S) is None
    assert block.rejected[f"{stream}_out_of_range"] == 1
    outs = [o for k in range(1, 6) for o in feed(block, k * 10 * S)]
    assert len(outs) == 5 and block.non_finite_outputs == 0
    assert all(np.isfinite(o.eta).all() and np.isfinite(o.nu).all() for o in outs)
