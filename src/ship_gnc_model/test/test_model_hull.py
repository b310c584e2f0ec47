"""The one hull outline: its shape from the vessel's length and beam, its FRD form for the
MPC, its posing at a pose, and the half-planes of a convex polygon (independent checks)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st
from shapely.geometry import Point, Polygon

from ship_gnc_model.hull import HullShape, hull_at, hull_points, hull_polygon
from ship_gnc_model.polygon import half_planes

sizes = st.tuples(st.floats(20.0, 450.0), st.floats(0.05, 0.45)).map(lambda t: (t[0], t[0] * t[1]))
poses = st.tuples(st.floats(-5e3, 5e3), st.floats(-5e3, 5e3), st.floats(-math.pi, math.pi))


@settings(max_examples=100, deadline=None)
@given(size=sizes)
def test_the_outline_is_a_convex_counter_clockwise_pentagon_of_the_ships_size(size):
    length, beam = size
    hull = HullShape(length, beam)
    poly = Polygon(hull.outline)
    assert poly.is_valid and poly.exterior.is_ccw and len(hull.outline) == 5
    assert poly.convex_hull.area == pytest.approx(poly.area, rel=1e-12)
    assert poly.area == pytest.approx(length * beam - 0.5 * beam * beam, rel=1e-12)  # the bow triangle: B^2 / 2
    x0, y0, x1, y1 = poly.bounds
    assert (x0, x1, y0, y1) == pytest.approx((-0.5 * length, 0.5 * length, -0.5 * beam, 0.5 * beam))
    assert poly.centroid.y == pytest.approx(0.0, abs=1e-9 * length)  # symmetric port / starboard
    assert hull.turn_radius_m == pytest.approx(math.hypot(0.5 * length, 0.5 * beam))


@settings(max_examples=100, deadline=None)
@given(size=sizes)
def test_the_frd_outline_is_the_mirror_image_from_the_bow(size):
    hull = HullShape(*size)
    frd = hull.outline_frd
    assert np.array_equal(frd[0], [0.5 * size[0], 0.0]) and not np.signbit(frd[0, 1])
    assert sorted(map(tuple, frd)) == sorted((x, 0.0 - y) for x, y in hull.outline)
    assert frd[1, 1] > 0.0  # starboard (FRD y) first after the bow
    assert Polygon(frd).exterior.is_ccw  # reflected, then reversed: counter-clockwise in its own axes again


@settings(max_examples=100, deadline=None)
@given(size=sizes, pose=poses)
def test_the_posed_hull_is_the_outline_moved_rigidly(size, pose):
    x, y, yaw = pose
    hull = HullShape(*size)
    pts = np.array(hull_points(x, y, yaw, *size))
    body = hull.outline
    # distances between vertices are kept, and the bow lies ahead along the yaw
    assert np.allclose(np.linalg.norm(pts[:, None] - pts[None], axis=2),
                       np.linalg.norm(body[:, None] - body[None], axis=2), atol=1e-9 * size[0])
    assert np.allclose(pts[2], [x + 0.5 * size[0] * math.cos(yaw), y + 0.5 * size[0] * math.sin(yaw)],
                       atol=1e-9 * max(size[0], abs(x), abs(y)))
    assert hull_polygon(x, y, yaw, *size).symmetric_difference(hull_at(hull, x, y, yaw)).area < 1e-6 * size[0]


convex = st.lists(st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)), min_size=3, max_size=12).map(
    lambda p: np.array(shapely.convex_hull(shapely.multipoints(p)).exterior.coords
                       if shapely.convex_hull(shapely.multipoints(p)).geom_type == "Polygon" else [[0, 0]] * 3))


@settings(max_examples=150, deadline=None)
@given(poly=convex, probe=st.tuples(st.floats(-1.5e3, 1.5e3), st.floats(-1.5e3, 1.5e3)), reverse=st.booleans())
def test_half_planes_hold_exactly_the_points_inside(poly, probe, reverse):
    shape = Polygon(poly)
    if shape.area < 1.0 or min(shape.exterior.length, 1e9) < 1.0:
        return
    verts = poly[:-1][::-1] if reverse else poly[:-1]
    try:
        normals, offsets = half_planes(verts)
    except ValueError:  # degenerate slivers: refused, never wrong
        return
    assert np.allclose(np.hypot(normals[:, 0], normals[:, 1]), 1.0)
    excess = float(np.max(normals @ np.asarray(probe) - offsets))
    point = Point(probe)
    if shape.contains(point):  # inside a convex polygon: minus the distance to its boundary
        assert excess == pytest.approx(-shape.exterior.distance(point), abs=1e-6)
    elif shape.distance(point) > 1e-6:
        assert excess > 0.0


def test_half_planes_refuse_what_is_not_a_convex_polygon():
    with pytest.raises(ValueError, match="convex"):
        half_planes(np.array([[0, 0], [10, 0], [5, 2], [10, 10], [0, 10.0]]))
    with pytest.raises(ValueError, match="3 distinct"):
        half_planes(np.array([[0, 0], [1, 0], [1, 1e-9]]))
    with pytest.raises(ValueError, match="finite"):
        half_planes(np.array([[0, 0], [1, 0], [np.nan, 1]]))
