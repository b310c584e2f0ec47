"""The corridor's cut loop, written once: nearest edge, cut, clip, repeated (see :mod:`corridor`).

A corridor near a quay takes two to four cuts against a handful of edges (a median of four
within reach of the seed, five seed vertices).  On arrays that small numpy's per-call cost
would be nearly all of the work, so :func:`_cut_kernel` is the loop scalar by scalar, in
numba's subset of Python.  It runs two ways from this one source (:mod:`ship_gnc_common.compiled`):
compiled by numba (the direct simulator) or as the plain Python function it is (the guidance
node, and without numba); no fast-math, IEEE operations as written, so the same cuts to the
last bit either way (``src/ship_guidance/test/test_corridor_cuts.py`` checks that, and the cuts' geometry
against shapely).
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np

from ship_gnc_common.compiled import compiled_or_none

# what the kernel ended on (its third result)
NO_EDGE_LEFT = 0  # every edge cut away: the region is free water
CUTS_USED_UP = 1  # max_cuts reached with edges left (a ragged coast): the caller takes the seed
REACHES_INTO_SEED = 2  # an edge touching the seed has no direction to cut along


def _cut_kernel(edges, seed, max_cuts, tolerance):  # pragma: no cover - compiled by numba
    """Cuts (max_cuts, 4: q_x, q_y and the unit normal), how many, and the ending (above).

    ``edges`` (S, 2, 2) is clipped in place; ``seed`` (m, 2) is the free seed's vertices."""
    def segment_distance(px, py, ax, ay, abx, aby, length2):
        """Distance of (px, py) to the segment a + t ab, and the foot (corridor._feet's order)."""
        t = (px - ax) * abx + (py - ay) * aby
        t /= length2
        if t < 0.0:
            t = 0.0
        if t > 1.0:
            t = 1.0
        fx, fy = ax + t * abx, ay + t * aby
        dx, dy = px - fx, py - fy
        return math.sqrt(dx * dx + dy * dy), fx, fy

    m = seed.shape[0]
    sab = np.empty((m, 2))
    slen2 = np.empty(m)
    mean_x, mean_y = 0.0, 0.0
    for j in range(m):
        k = j + 1 if j + 1 < m else 0
        sab[j, 0] = seed[k, 0] - seed[j, 0]
        sab[j, 1] = seed[k, 1] - seed[j, 1]
        slen2[j] = max(sab[j, 0] * sab[j, 0] + sab[j, 1] * sab[j, 1], 1e-300)
        mean_x += seed[j, 0]
        mean_y += seed[j, 1]
    mean_x /= m
    mean_y /= m
    cuts = np.empty((max_cuts, 4))
    count = edges.shape[0]
    n_cuts = 0
    for _ in range(max_cuts):
        if count == 0:
            return cuts, n_cuts, NO_EDGE_LEFT
        # the nearest edge: per edge its nearest seed vertex and the nearest of its ends to a side
        best, s_best, from_vertex = math.inf, -1, True
        for s in range(count):
            ax, ay = edges[s, 0, 0], edges[s, 0, 1]
            abx, aby = edges[s, 1, 0] - ax, edges[s, 1, 1] - ay
            length2 = max(abx * abx + aby * aby, 1e-300)
            best_v = math.inf
            for i in range(m):
                d = segment_distance(seed[i, 0], seed[i, 1], ax, ay, abx, aby, length2)[0]
                if d < best_v:
                    best_v = d
            best_end = math.inf  # the nearer of the edge's two ends to any side of the seed
            for e in range(2):
                px, py = edges[s, e, 0], edges[s, e, 1]
                for j in range(m):
                    d = segment_distance(px, py, seed[j, 0], seed[j, 1], sab[j, 0], sab[j, 1], slen2[j])[0]
                    if d < best_end:
                        best_end = d
            value = min(best_v, best_end)
            if value < best:  # the first least edge
                best, s_best = value, s
                from_vertex = best_v <= best_end
        s = s_best
        ax, ay = edges[s, 0, 0], edges[s, 0, 1]
        abx, aby = edges[s, 1, 0] - ax, edges[s, 1, 1] - ay
        if from_vertex:  # the seed vertex nearest to the edge, and its foot on the edge
            length2 = max(abx * abx + aby * aby, 1e-300)
            dmin, ox, oy, qx, qy = math.inf, 0.0, 0.0, 0.0, 0.0
            for i in range(m):
                d, fx, fy = segment_distance(seed[i, 0], seed[i, 1], ax, ay, abx, aby, length2)
                if d < dmin:
                    dmin, ox, oy, qx, qy = d, seed[i, 0], seed[i, 1], fx, fy
        else:  # the edge's end nearest to a side (the second only when strictly nearer), its foot
            e = 0
            d0, d1 = math.inf, math.inf
            for j in range(m):
                d0 = min(d0, segment_distance(edges[s, 0, 0], edges[s, 0, 1], seed[j, 0], seed[j, 1],
                                               sab[j, 0], sab[j, 1], slen2[j])[0])
                d1 = min(d1, segment_distance(edges[s, 1, 0], edges[s, 1, 1], seed[j, 0], seed[j, 1],
                                               sab[j, 0], sab[j, 1], slen2[j])[0])
            if d1 < d0:
                e = 1
            qx, qy = edges[s, e, 0], edges[s, e, 1]
            dmin, ox, oy = math.inf, 0.0, 0.0
            for j in range(m):
                d, fx, fy = segment_distance(qx, qy, seed[j, 0], seed[j, 1], sab[j, 0], sab[j, 1], slen2[j])
                if d < dmin:
                    dmin, ox, oy = d, fx, fy
        nx, ny = qx - ox, qy - oy
        gap = math.sqrt(nx * nx + ny * ny)
        if gap > tolerance:
            nx, ny = nx / gap, ny / gap
        else:  # the edge touches the seed: cut along the edge itself, on the far side of the seed
            along = math.sqrt(abx * abx + aby * aby)
            if not along > 0.0:
                return cuts, n_cuts, REACHES_INTO_SEED
            nx, ny = aby / along, -abx / along
            if nx * (qx - mean_x) + ny * (qy - mean_y) < 0.0:
                nx, ny = -nx, -ny
        unit = math.sqrt(nx * nx + ny * ny)
        cuts[n_cuts, 0], cuts[n_cuts, 1] = qx, qy
        cuts[n_cuts, 2], cuts[n_cuts, 3] = nx / unit, ny / unit
        n_cuts += 1
        # the parts of the edges strictly on the seed's side of the cut, compacted in place
        kept = 0
        for k in range(count):
            p0x, p0y, p1x, p1y = edges[k, 0, 0], edges[k, 0, 1], edges[k, 1, 0], edges[k, 1, 1]
            s0 = (p0x - qx) * nx + (p0y - qy) * ny
            s1 = (p1x - qx) * nx + (p1y - qy) * ny
            in0, in1 = s0 < -tolerance, s1 < -tolerance
            if not (in0 or in1):
                continue
            if in0 != in1:  # crossing: the end beyond (or on) the line moves to where the edge meets it
                t = s0 / (s0 - s1)
                mx, my = p0x + t * (p1x - p0x), p0y + t * (p1y - p0y)
                if in0:
                    p1x, p1y = mx, my
                else:
                    p0x, p0y = mx, my
            edges[kept, 0, 0], edges[kept, 0, 1], edges[kept, 1, 0], edges[kept, 1, 1] = p0x, p0y, p1x, p1y
            kept += 1
        count = kept
    return cuts, n_cuts, NO_EDGE_LEFT if count == 0 else CUTS_USED_UP


@cache
def compiled_cut_kernel():
    """The numba-compiled :func:`_cut_kernel` (cached on disk), or None without numba."""
    return compiled_or_none(_cut_kernel)


def cut_loop(edges: np.ndarray, seed_vertices: np.ndarray, max_cuts: int, tolerance: float,
             compiled: bool = False) -> tuple[list[tuple[tuple[float, float], tuple[float, float]]], int]:
    """The cuts ((q, unit normal) pairs) of the edges (S, 2, 2) around the convex seed
    (m, 2), and how the loop ended (the codes above): each cut is the separating line of the
    seed and the nearest edge left, the edges beyond it dropped and those crossing it clipped.
    ``compiled``: by numba's compilation of :func:`_cut_kernel` where numba is installed."""
    kernel = (compiled_cut_kernel() if compiled else None) or _cut_kernel
    work = np.array(edges, dtype=float, order="C").reshape(-1, 2, 2)
    cuts, n, ending = kernel(work, np.ascontiguousarray(seed_vertices, dtype=float), int(max_cuts), float(tolerance))
    return [((c[0], c[1]), (c[2], c[3])) for c in cuts[:n].tolist()], int(ending)
