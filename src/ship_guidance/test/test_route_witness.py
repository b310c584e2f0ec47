"""The no-route witness (ship_guidance.route_witness) that judges refusals in the benches:
it names a reason exactly where the hull's centre cannot get from start to berth. No ROS."""

from __future__ import annotations

import pytest
from shapely.geometry import LineString, box

from ship_guidance.harbour_map import HarbourMap, Origin
from ship_guidance.route_witness import no_route_witness

B, MARGIN = 28.0, 4.0  # the centre needs 18 m from every obstacle


def wall_with_gap(gap_m: float) -> HarbourMap:
    """A wall across y = 0 from x = -2000 to 2000, with a gap ``gap_m`` wide at x = 0, closed at its ends."""
    land = box(-2000.0, -20.0, 2000.0, 20.0).difference(box(-0.5 * gap_m, -30.0, 0.5 * gap_m, 30.0))
    land = land.union(box(-2100.0, -2000.0, -2000.0, 2000.0)).union(box(2000.0, -2000.0, 2100.0, 2000.0))
    land = land.union(box(-2100.0, 2000.0, 2100.0, 2100.0))  # the north side is enclosed
    return HarbourMap(land=land, quays=[], origin=Origin(60.0, 25.0), source="wall")


@pytest.mark.parametrize(("gap", "blocked"), [(30.0, True), (35.9, True), (36.5, False), (200.0, False)])
def test_a_gap_narrower_than_the_hull_and_margins_is_a_witness(gap, blocked):
    why = no_route_witness(wall_with_gap(gap), (0.0, -800.0, 0.0), (0.0, 800.0, 0.0), B, MARGIN)
    assert bool(why) == blocked
    if blocked:
        assert "does not connect start and berth" in why


def test_a_berth_closer_to_a_quay_than_half_beam_and_margin_is_a_witness():
    harbour = HarbourMap(land=box(-5000, 5000, -4000, 6000), quays=[LineString([(-500.0, 17.0), (500.0, 17.0)])],
                         origin=Origin(60.0, 25.0), source="quay")
    assert "the berth lies within 18 m" in no_route_witness(harbour, (0.0, -800.0, 0.0), (0.0, 0.0, 0.0), B, MARGIN)
    assert no_route_witness(harbour, (0.0, -800.0, 0.0), (0.0, -2.0, 0.0), B, MARGIN) == ""
