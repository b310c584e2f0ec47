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
    from ship_gnc_run.stack import stack_parameters
    from ship_gnc_sim.direct import DirectSimulator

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


@pytest.mark.slow
def test_the_first_cut_is_at_the_nearest_pair_of_the_plain_form_bit_for_bit():
    """The cut loop's first cut (``corridor_cuts._cut_kernel``, one cut allowed) passes through
    the obstacle point of the nearest (seed, edge) pair the array form finds, normal along their
    difference."""
    from ship_guidance import corridor_cuts as cc

    rng = np.random.default_rng(11)
    for _ in range(1000):
        seed = convex_polygon(rng)[:, :] * 0.1
        seed = seed[np.linalg.norm(np.roll(seed, -1, axis=0) - seed, axis=1) > 0.0]
        edges = rng.uniform(-800.0, 800.0, (rng.integers(1, 12), 2, 2))
        if rng.random() < 0.3:  # an edge end on a seed vertex, a zero-length edge: ties and degenerate cases
            edges[0, 0] = seed[0]
            edges[-1, 1] = edges[-1, 0]
        _, on_seed, q = reference_nearest_edge(seed, edges)
        cuts, ending = cc.cut_loop(edges.copy(), seed, 1, cor.INSIDE_TOLERANCE_M)
        gap = float(np.linalg.norm(q - on_seed))
        if ending == cc.REACHES_INTO_SEED or gap <= cor.INSIDE_TOLERANCE_M:
            continue  # touching: the cut runs along the edge instead
        (got_q, normal), = cuts
        assert got_q == (float(q[0]), float(q[1]))
        assert np.allclose(normal, (q - on_seed) / gap, rtol=1e-12, atol=1e-12)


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


# --- the per-step small-array forms in Python floats (the direct loop's second round) -------------
def awkward_numbers(rng: np.random.Generator, size: int) -> np.ndarray:
    """Finite values of every scale with signed zeros among them."""
    v = rng.normal(size=size) * 10.0 ** rng.integers(-8, 8, size)
    v[rng.random(size) < 0.15] = 0.0
    v[rng.random(size) < 0.15] = -0.0
    return v


def test_wire_body_is_the_double_reflection_bit_for_bit():
    from ship_gnc_common import frames
    from ship_gnc_sim.closed_loop import wire_body

    rng = np.random.default_rng(21)
    for _ in range(300):
        v = awkward_numbers(rng, 3)
        if rng.random() < 0.2:
            v[rng.integers(3)] = rng.choice([np.nan, np.inf, -np.inf])
        assert wire_body(v).tobytes() == frames.flu_to_frd(frames.frd_to_flu(v)).tobytes()


def test_all_finite_matches_numpy_on_small_and_large_arrays():
    from ship_gnc_common.stamps import all_finite

    rng = np.random.default_rng(22)
    for _ in range(400):
        v = awkward_numbers(rng, int(rng.integers(0, 40))).astype(rng.choice([np.float64, np.float32]))
        if len(v) and rng.random() < 0.5:
            v[rng.integers(len(v))] = rng.choice([np.nan, np.inf, -np.inf])
        assert all_finite(v) == bool(np.isfinite(v).all())


def test_plant_saturation_in_floats_is_np_clip():
    from ship_gnc_model.dynamics import ShipModel
    from ship_gnc_run.stack import cached_vessel

    model = ShipModel(cached_vessel("ropax_ferry"))
    rng = np.random.default_rng(23)
    hi = np.asarray(model.vessel.thrusters.max_force, dtype=float)
    for _ in range(500):
        tau = awkward_numbers(rng, 3) * 1e4
        pick = rng.random(3)
        tau = np.where(pick < 0.2, hi, np.where(pick < 0.3, -hi, tau))  # on a limit exactly
        assert np.array(model.saturate_floats(tau.tolist())).tobytes() == model.saturate(tau).tobytes()


def test_speed_schedule_lookups_match_the_numpy_forms():
    from ship_guidance.speed_schedule import SpeedSchedule, SpeedScheduleSettings

    rng = np.random.default_rng(24)
    for _ in range(20):
        pts = np.cumsum(rng.uniform(-400.0, 400.0, (int(rng.integers(2, 7)), 2)), axis=0)
        sched = SpeedSchedule(pts, SpeedScheduleSettings(), 180.0)
        for _ in range(50):
            leg = int(rng.integers(-1, len(pts)))
            x, y = (float(v) for v in rng.uniform(-3e3, 3e3, 2))
            k = min(max(leg, 0), len(pts) - 2)
            a, d = sched.points[k], sched.points[k + 1] - sched.points[k]
            length = float(np.hypot(*d))
            t = ((x - a[0]) * d[0] + (y - a[1]) * d[1]) / length
            want = float(sched.cumulative_m[k] + min(max(float(t), 0.0), length))
            assert sched.along(x, y, leg) == want
            s = float(rng.uniform(-10.0, sched.total_m + 10.0))
            i = int(np.searchsorted(sched.s_grid, min(max(s, 0.0), sched.total_m), side="right"))
            lo, hi = max(i - 1, 0), min(i, len(sched.limit) - 1)
            limit = float(min(sched.limit[lo], sched.limit[hi]))
            assert sched.limit_at(s) == limit
            reach = s + limit * sched.settings.preview_s
            lo = int(np.searchsorted(sched.s_grid, s, side="right")) - 1
            hi = int(np.searchsorted(sched.s_grid, reach, side="right"))
            assert sched.preview_limit(s) == float(min(sched.limit[max(lo, 0):max(hi, lo + 1) + 1].min(), limit))


def test_state_generator_and_vessel_frame_reference_match_the_array_forms():
    from ship_gnc_common.frames import wrap_angle
    from ship_navigation.state_generator import StateGenerator, earth_to_vessel_parallel, reference_in_vessel_frame

    rng = np.random.default_rng(25)
    gen, prev = StateGenerator(), None
    for k in range(300):
        eta, nu, tau = awkward_numbers(rng, 3) * 100.0, awkward_numbers(rng, 3), awkward_numbers(rng, 3) * 1e5
        if prev is None:
            d_eta = d_nu = d_tau = np.zeros(3)
        else:
            d_xy = earth_to_vessel_parallel(eta[:2] - prev[0][:2], float(eta[2]))
            d_eta = np.array([d_xy[0], d_xy[1], wrap_angle(float(eta[2] - prev[0][2]))])
            d_nu, d_tau = nu - prev[1], tau - prev[2]
        want = np.concatenate([d_eta, d_nu, d_tau, np.zeros(3), nu, tau])
        assert gen.update(k, eta, nu, tau).tobytes() == want.tobytes()
        prev = (eta, nu, tau)
        ref = awkward_numbers(rng, 3) * 100.0
        xy = earth_to_vessel_parallel(ref[:2] - eta[:2], float(eta[2]))
        want = np.array([xy[0], xy[1], wrap_angle(float(ref[2]) - float(eta[2]))])
        assert reference_in_vessel_frame(ref, eta).tobytes() == want.tobytes()


def reference_clip_edges(edges: np.ndarray, q: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """The corridor's edge clipping in array form (n'(p - q) as two products and a sum)."""
    rel = edges - q
    side = rel[..., 0] * normal[0] + rel[..., 1] * normal[1]  # (S, 2)
    inside = side < -cor.INSIDE_TOLERANCE_M
    in0, in1 = inside[:, 0], inside[:, 1]
    keep = in0 | in1
    crossing = keep ^ (in0 & in1)
    if not crossing.any():
        return edges[keep]
    edges, side, inside, crossing = edges[keep], side[keep], inside[keep], crossing[keep]
    e, sd = edges[crossing], side[crossing]
    t = sd[:, 0] / (sd[:, 0] - sd[:, 1])  # where the edge meets the cut line
    meet = e[:, 0] + t[:, None] * (e[:, 1] - e[:, 0])
    outer = ~inside[crossing]  # the end beyond (or on) the line moves onto it
    e[outer[:, 0], 0] = meet[outer[:, 0]]
    e[outer[:, 1], 1] = meet[outer[:, 1]]
    edges[crossing] = e
    return edges


def test_the_cut_loop_clips_the_edges_as_the_array_form():
    """After its first cut the loop keeps (in place, compacted) the edge parts on the seed's
    side of it: the array form's clipping of the edges by that cut.  The loop clips with the
    normal before its last rescaling to unit length (the cut it returns is rescaled: an ulp
    apart), so the two agree to rounding, not to the bit."""
    from ship_guidance import corridor_cuts as cc

    rng = np.random.default_rng(27)
    for _ in range(3000):
        seed = convex_polygon(rng) * 0.05
        seed = seed[np.linalg.norm(np.roll(seed, -1, axis=0) - seed, axis=1) > 0.0]
        edges = rng.uniform(-500.0, 500.0, (int(rng.integers(1, 9)), 2, 2))
        if rng.random() < 0.3:  # a zero-length edge
            edges[-1, 1] = edges[-1, 0]
        work = edges.copy()
        cuts, n, ending = cc._cut_kernel(work, seed, 1, cor.INSIDE_TOLERANCE_M)
        if n != 1:
            continue
        q, normal = cuts[0, :2], cuts[0, 2:]
        want = reference_clip_edges(edges.copy(), q, normal)
        assert (ending == cc.NO_EDGE_LEFT) == (len(want) == 0)
        assert np.allclose(work[:len(want)], want, rtol=1e-12, atol=1e-9)
