"""The corridor cut loop, one source (``corridor_cuts._cut_kernel``) run compiled by numba and
as plain Python: the same cuts to the last bit on random seeds and edges, including the
degenerate cases the loop has branches for (an edge touching the seed, a zero-length edge on
it, an end on a cut line, ties), and over a whole docking; and the cuts' geometry against
shapely (each cut keeps the seed, the first passes through the nearest obstacle point, the
region left holds no obstacle)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from ship_guidance import corridor as cor
from ship_guidance import corridor_cuts as cc

MAX_CUTS = 64


def random_seed(rng: np.random.Generator) -> np.ndarray:
    """A convex polygon (m, 2) of 3-9 vertices around a random centre, either orientation."""
    ang = np.sort(rng.uniform(0.0, 2.0 * np.pi, rng.integers(3, 10)))
    pts = np.column_stack([np.cos(ang) * rng.uniform(20.0, 120.0), np.sin(ang) * rng.uniform(5.0, 60.0)])
    c, s = math.cos(a := rng.uniform(-math.pi, math.pi)), math.sin(a)
    pts = pts @ np.array([[c, s], [-s, c]]) + rng.uniform(-3e3, 3e3, 2)
    pts = pts[np.hypot(*(np.roll(pts, -1, axis=0) - pts).T) > 0.0]
    return pts[::-1].copy() if rng.random() < 0.5 else pts


def random_edges(rng: np.random.Generator, seed: np.ndarray) -> np.ndarray:
    """Edges (S, 2, 2) scattered around the seed, with the degenerate cases now and then."""
    centre = seed.mean(axis=0)
    count = int(rng.integers(0, 14))
    edges = centre + rng.uniform(-700.0, 700.0, (count, 2, 2))
    if count and rng.random() < 0.2:  # an edge end on a seed vertex: it touches the seed
        edges[0, 0] = seed[int(rng.integers(len(seed)))]
    if count and rng.random() < 0.1:  # a zero-length edge on a seed vertex: no direction to cut along
        edges[-1, 0] = edges[-1, 1] = seed[0]
    if count > 1 and rng.random() < 0.2:  # the same edge twice: ties go to the first
        edges[1] = edges[0]
    if count and rng.random() < 0.2:  # a zero-length edge off the seed (a point obstacle)
        edges[-1, 1] = edges[-1, 0]
    return edges


def by_python(edges: np.ndarray, seed: np.ndarray) -> tuple[list, int]:
    return by_kernel(cc._cut_kernel, edges, seed)


def by_kernel(kernel, edges: np.ndarray, seed: np.ndarray) -> tuple[list, int]:
    cuts, n, ending = kernel(edges.copy(), seed.copy(), MAX_CUTS, cor.INSIDE_TOLERANCE_M)
    return [((c[0], c[1]), (c[2], c[3])) for c in cuts[:n].tolist()], int(ending)


def bits(cuts: list) -> list[bytes]:
    return [np.array(c, dtype=float).tobytes() for c in cuts]


@pytest.fixture(scope="module")
def compiled():
    kernel = cc.compiled_cut_kernel()
    assert kernel is not None, "numba is a dependency (src/ship_gnc_bringup/test/test_install.py)"
    return kernel


@pytest.mark.slow
@pytest.mark.parametrize("seed_value", range(4))
def test_the_compiled_loop_gives_the_python_loops_cuts_bit_for_bit(compiled, seed_value):
    rng = np.random.default_rng(seed_value)
    endings = set()
    for _ in range(700):
        seed = random_seed(rng)
        edges = random_edges(rng, seed)
        want_cuts, want_end = by_python(edges, seed)
        got_cuts, got_end = by_kernel(compiled, edges, seed)
        assert got_end == want_end and bits(got_cuts) == bits(want_cuts)
        endings.add(want_end)
    assert endings >= {cc.NO_EDGE_LEFT, cc.REACHES_INTO_SEED}  # the generator reaches the branches


def test_the_cuts_keep_the_seed_start_at_the_nearest_obstacle_and_leave_no_obstacle_inside():
    """Independent of the loop's code (shapely distances and GEOS clipping)."""
    import shapely
    from shapely.geometry import LineString, MultiLineString, Polygon

    rng = np.random.default_rng(12)
    checked = 0
    for _ in range(300):
        seed = random_seed(rng)
        edges = random_edges(rng, seed)
        cuts, ending = cc.cut_loop(edges, seed, MAX_CUTS, cor.INSIDE_TOLERANCE_M)
        if ending != cc.NO_EDGE_LEFT or not cuts:
            continue
        seed_poly = Polygon(seed)
        lines = MultiLineString([LineString(e) if np.any(e[0] != e[1]) else LineString([e[0], e[0] + 1e-9])
                                 for e in edges])
        if seed_poly.distance(lines) <= 10 * cor.INSIDE_TOLERANCE_M:
            continue  # touching: the cut runs along the edge (its own branch, bit-checked above)
        for q, n in cuts:  # every cut keeps the whole seed
            assert np.max((seed - q) @ np.asarray(n)) <= cor.INSIDE_TOLERANCE_M + 1e-9
            assert math.hypot(*n) == pytest.approx(1.0, abs=1e-12)
        q0 = shapely.Point(cuts[0][0])  # the first cut: through the obstacle point nearest to the seed
        assert lines.distance(q0) == pytest.approx(0.0, abs=1e-6)
        assert seed_poly.distance(q0) == pytest.approx(seed_poly.distance(lines), rel=1e-9, abs=1e-6)
        lo, hi = seed.min(axis=0) - 2e3, seed.max(axis=0) + 2e3
        region = cor.clip_convex([(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1])], cuts)
        assert region and Polygon(region).contains(seed_poly.buffer(-1e-6))
        assert not Polygon(region).buffer(-2 * cor.INSIDE_TOLERANCE_M).intersects(lines)
        checked += 1
    assert checked > 100


def test_a_ragged_coast_uses_the_cuts_up(compiled):
    """Many short edges on an arc round the seed and few cuts allowed: both paths stop with
    edges left, after the same cuts."""
    seed = np.array([[0.0, 0.0], [40.0, 0.0], [40.0, 10.0], [0.0, 10.0]])
    ang = np.linspace(0.0, 2.0 * np.pi, 200, endpoint=False)
    ring = np.column_stack([np.cos(ang), np.sin(ang)]) * 300.0 + [20.0, 5.0]
    edges = np.stack([ring, np.roll(ring, -1, axis=0)], axis=1)
    want_cuts, want_end = cc.cut_loop(edges.copy(), seed, 5, cor.INSIDE_TOLERANCE_M)
    cuts, n, ending = compiled(edges.copy(), seed, 5, cor.INSIDE_TOLERANCE_M)
    assert want_end == ending == cc.CUTS_USED_UP and n == 5
    assert bits([((c[0], c[1]), (c[2], c[3])) for c in cuts[:n].tolist()]) == bits(want_cuts)


@pytest.mark.slow
def test_a_dockings_corridors_are_the_same_compiled_and_in_python(monkeypatch):
    """South Harbour's calm docking: every grown corridor, compiled against the Python loop."""
    from ship_gnc_run.stack import stack_parameters
    from ship_gnc_sim.direct import DirectSimulator

    seen: list[tuple[np.ndarray, np.ndarray]] = []
    original = cc.cut_loop

    def both(local, seed_vertices, max_cuts, tolerance, compiled=False):
        got = original(local, seed_vertices, max_cuts, tolerance, compiled=True)
        want = original(local.copy(), seed_vertices, max_cuts, tolerance, compiled=False)
        seen.append((np.array(got[0]).ravel(), np.array(want[0]).ravel()))
        assert got[1] == want[1]
        return got

    monkeypatch.setattr(cor, "cut_loop", both)
    sim = DirectSimulator(stack_parameters("south_harbour"))
    sim.run()
    assert sim.outcome()[0] == "docked"
    assert len(seen) > 50  # corridors grown near the quays
    assert all(g.tobytes() == w.tobytes() for g, w in seen)


def test_clip_convex_is_the_geos_intersection_of_the_half_planes():
    """The region's clipping in Python floats against GEOS: a box cut by random half-planes
    through points inside it gives the same polygon (to 1e-7 m), counter-clockwise, with no
    repeated or collinear vertex, and nothing when the cuts leave nothing."""
    import shapely
    from shapely.geometry import Polygon

    rng = np.random.default_rng(5)
    emptied = 0
    for _ in range(400):
        minx, miny = rng.uniform(-3e3, 3e3, 2)
        maxx, maxy = minx + rng.uniform(50.0, 2e3), miny + rng.uniform(50.0, 2e3)
        box = [(minx, miny), (maxx, miny), (maxx, maxy), (minx, maxy)]
        cuts, want = [], shapely.box(minx, miny, maxx, maxy)
        for _ in range(int(rng.integers(1, 7))):
            q = (float(rng.uniform(minx, maxx)), float(rng.uniform(miny, maxy)))
            a = rng.uniform(-math.pi, math.pi)
            n = (math.cos(a), math.sin(a))
            cuts.append((q, n))
            big = 1e5  # the half-plane n'(p - q) <= 0 as a large polygon
            t = (-n[1] * big, n[0] * big)
            half = Polygon([(q[0] + t[0], q[1] + t[1]), (q[0] + t[0] - n[0] * big, q[1] + t[1] - n[1] * big),
                            (q[0] - t[0] - n[0] * big, q[1] - t[1] - n[1] * big), (q[0] - t[0], q[1] - t[1])])
            want = want.intersection(half)
        got = cor.clip_convex(box, cuts)
        if want.is_empty or want.area < 1e-6:
            emptied += not got
            assert not got or Polygon(got).area < 1e-6
            continue
        region = Polygon(got)
        assert region.is_valid and region.exterior.is_ccw
        assert region.symmetric_difference(want).area < 1e-7 * max(1.0, want.length)
        assert shapely.hausdorff_distance(region.exterior, want.exterior) < 1e-7
        pts = np.array(got)
        for k in range(len(pts)):  # strictly convex: every turn a left one, no vertex repeated
            a, b, c = pts[k - 1], pts[k], pts[(k + 1) % len(pts)]
            assert (b - a)[0] * (c - a)[1] - (b - a)[1] * (c - a)[0] > 0.0
    assert emptied > 0  # the generator reaches the empty case


def test_clip_convex_drops_a_vertex_on_the_chord_of_its_neighbours():
    square_with_midpoint = [(0.0, 0.0), (5.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]
    assert cor.clip_convex(square_with_midpoint, []) == [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]
    # a cut through a vertex keeps it once; a cut along a side changes nothing
    box = [(0.0, 0.0), (10.0, 0.0), (10.0, 10.0), (0.0, 10.0)]
    assert cor.clip_convex(box, [((0.0, 0.0), (0.0, -1.0))]) == box
    half = cor.clip_convex(box, [((10.0, 0.0), (math.sqrt(0.5), math.sqrt(0.5)))])  # keeps x + y <= 10
    assert sorted(half) == sorted([(0.0, 0.0), (10.0, 0.0), (0.0, 10.0)])
