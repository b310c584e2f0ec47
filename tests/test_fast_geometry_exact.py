"""The hot-path geometry written for small arrays gives the same bits as its plain numpy form.

The direct simulator's speed (issue 10) comes partly from spelling out 2-vector arithmetic
in the corridor and the MPC's obstacle rows.  These references are the straightforward
forms they replaced (np.roll, np.linalg.norm, einsum over the last axis); the fast forms
must agree with them exactly, not to a tolerance, so that a run is the same run."""

from __future__ import annotations

import numpy as np
import pytest

from ship_guidance import corridor as cor
from ship_mpc.obstacle_rows import CORNERS_PER_EDGE, MIN_EDGE_M, ObstacleRows, half_planes


def reference_half_planes(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pts = np.asarray(vertices, dtype=float)
    pts = pts[np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1) > MIN_EDGE_M]
    edges = np.roll(pts, -1, axis=0) - pts
    cross = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
    sign = 1.0 if np.sum(cross) > 0 else -1.0
    normals = sign * np.column_stack([edges[:, 1], -edges[:, 0]])
    normals /= np.linalg.norm(normals, axis=1)[:, None]
    return normals, np.einsum("ij,ij->i", normals, pts)


def convex_polygon(rng: np.random.Generator) -> np.ndarray:
    ang = np.sort(rng.uniform(0.0, 2.0 * np.pi, rng.integers(3, 12)))
    pts = np.column_stack([np.cos(ang), np.sin(ang)]) * rng.uniform(10.0, 1000.0) + rng.uniform(-3e3, 3e3, 2)
    if rng.random() < 0.5:
        pts = pts[::-1]
    if rng.random() < 0.3:  # a repeated vertex: a zero-length edge to drop
        pts = np.vstack([pts[:2], pts[1:2], pts[2:]])
    return pts.astype(np.float32).astype(float)  # as the corridor arrives (Point32)


@pytest.mark.parametrize("seed", range(3))
def test_half_planes_match_the_plain_form_bit_for_bit(seed):
    rng = np.random.default_rng(seed)
    for _ in range(500):
        pts = convex_polygon(rng)
        normals, offsets = half_planes(pts)
        ref_n, ref_o = reference_half_planes(pts)
        assert np.array_equal(normals, ref_n) and np.array_equal(offsets, ref_o)


def reference_prepare(rows: ObstacleRows, normals, offsets, x0, previous):
    """(g, h, clearance) as the einsum form computes them."""
    qp, n = rows.qp, rows.qp.horizon
    free = (qp.pose_x0 @ x0).reshape(n, 3)
    guide = free if previous is None else previous
    path = np.vstack([np.zeros((1, 2)), guide[:, :2]])
    speed = np.linalg.norm(np.diff(path, axis=0), axis=1) / rows.ts
    margin = np.minimum(rows.margin_m + rows.margin_per_mps * speed, rows.margin_max_m)
    offsets = offsets[None, :] - margin[:, None]
    psi = guide[:, 2]
    c, s = np.cos(psi), np.sin(psi)
    px, py = rows.points[:, 0], rows.points[:, 1]
    rc = np.stack([c[:, None] * px - s[:, None] * py, s[:, None] * px + c[:, None] * py], axis=2)
    drc = np.stack([-s[:, None] * px - c[:, None] * py, c[:, None] * px - s[:, None] * py], axis=2)
    lean = np.einsum("npd,md->nmp", rc, normals)
    top = np.argsort(-lean, axis=2)[..., :CORNERS_PER_EDGE]
    lean_top = np.take_along_axis(lean, top, axis=2)
    slope = np.einsum("nmcd,md->nmc", drc[np.arange(n)[:, None, None], top], normals)
    edges = np.broadcast_to(normals[None, :, None, :], (*top.shape, 2))
    g = np.concatenate([edges, slope[..., None]], axis=3).reshape(n, -1, 3)
    off = np.broadcast_to(offsets[:, :, None], top.shape)
    h = (off - lean_top + psi[:, None, None] * slope).reshape(n, -1)
    h[rows.steps:] = 1e30
    clearance = (off - (guide[:, :2] @ normals.T)[:, :, None] - lean_top).reshape(n, -1)
    return g, h, clearance


@pytest.fixture(scope="module")
def ferry_controller():
    """South Harbour's MPC as the direct simulator builds it (obstacle rows on)."""
    from ship_gnc_bringup.direct import DirectSimulator, stack_parameters

    return DirectSimulator(stack_parameters("south_harbour")).controller


def test_obstacle_rows_match_the_einsum_form_bit_for_bit(ferry_controller):
    ctl = ferry_controller
    assert ctl.obstacle_rows is not None
    rows = ctl.obstacle_rows
    rng = np.random.default_rng(5)
    for _ in range(300):
        normals, offsets = half_planes(convex_polygon(rng) * 0.3)
        x0 = rng.normal(size=ctl.qp.pose_x0.shape[1]) * rng.uniform(0.01, 10.0)
        previous = None if rng.random() < 0.3 else rng.normal(size=(ctl.qp.horizon, 3)) * [100.0, 100.0, 1.0]
        if previous is not None and rng.random() < 0.2:
            previous[:, 2] = 0.0  # hull points tied in how far they lean: the same two must be chosen
        rows.prepare(normals, offsets, x0, previous)
        g, h, clearance = reference_prepare(rows, normals, offsets, x0, previous)
        assert np.array_equal(rows._g, g) and np.array_equal(rows._h, h)
        assert np.array_equal(rows._clearance(), clearance)


def reference_nearest_edge(v: np.ndarray, edges: np.ndarray):
    def to_segments(p, a, b):
        ab = b - a
        length2 = np.maximum(np.einsum("...i,...i->...", ab, ab), 1e-300)
        t = np.clip(np.einsum("...i,...i->...", p - a, ab) / length2, 0.0, 1.0)
        foot = a + t[..., None] * ab
        return np.linalg.norm(p - foot, axis=-1), foot

    d_v, feet_v = to_segments(v[:, None, :], edges[None, :, 0], edges[None, :, 1])
    ends = edges.reshape(-1, 2)
    d_e, feet_e = to_segments(ends[:, None, :], v[None], np.roll(v, -1, axis=0)[None])
    iv = np.argmin(d_v, axis=0)
    best_v = d_v[iv, np.arange(len(edges))]
    ie = np.argmin(d_e, axis=1)
    per_end = d_e[np.arange(len(ends)), ie].reshape(-1, 2)
    pick = np.argmin(per_end, axis=1)
    best_e = per_end[np.arange(len(edges)), pick]
    s = int(np.argmin(np.minimum(best_v, best_e)))
    if best_v[s] <= best_e[s]:
        return s, v[iv[s]], feet_v[iv[s], s]
    end = 2 * s + int(pick[s])
    return s, feet_e[end, ie[end]], ends[end]


def test_nearest_edge_matches_the_plain_form_bit_for_bit():
    rng = np.random.default_rng(11)
    for _ in range(1000):
        seed = convex_polygon(rng)[:, :] * 0.1
        seed = seed[np.linalg.norm(np.roll(seed, -1, axis=0) - seed, axis=1) > 0.0]
        edges = rng.uniform(-800.0, 800.0, (rng.integers(1, 12), 2, 2))
        if rng.random() < 0.3:  # an edge end on a seed vertex, a zero-length edge: ties and degenerate cases
            edges[0, 0] = seed[0]
            edges[-1, 1] = edges[-1, 0]
        got = cor.nearest_edge(seed, edges)
        want = reference_nearest_edge(seed, edges)
        assert got[0] == want[0] and np.array_equal(got[1], want[1]) and np.array_equal(got[2], want[2])


def test_rows_cleared_by_the_bound_are_kept_by_the_prepared_rows(ferry_controller):
    """ObstacleRows.clears bounds every row's excess from above: whenever it says the poses keep
    all rows, the rows formed in full say so too (then the controller may skip forming them)."""
    ctl = ferry_controller
    rows = ctl.obstacle_rows
    rng = np.random.default_rng(9)
    cleared = 0
    for _ in range(400):
        ang = np.sort(rng.uniform(0.0, 2.0 * np.pi, rng.integers(3, 12)))
        corridor = np.column_stack([np.cos(ang), np.sin(ang)]) * rng.uniform(100.0, 2000.0) + rng.normal(0, 50, 2)
        normals, offsets = half_planes(corridor)
        x0 = rng.normal(size=ctl.qp.pose_x0.shape[1]) * rng.uniform(0.01, 10.0)
        previous = None if rng.random() < 0.3 else rng.normal(size=(ctl.qp.horizon, 3)) * [100.0, 100.0, 1.0]
        spread = [rng.uniform(1.0, 300.0), rng.uniform(1.0, 300.0), rng.uniform(0.01, 1.0)]
        pose = rng.normal(size=(ctl.qp.horizon, 3)) * spread
        rows.defer(normals, offsets, x0, previous)
        if rows.clears(pose):
            cleared += 1
            assert rows.violation(pose) < 0.0
        else:
            rows.violation(pose)  # formed on demand
        assert rows._deferred is None
    assert cleared > 20  # the bound is not vacuous on these draws
