"""Random alongside berths: continuous quay walls and river banks (seeded, local metres). No ROS.

The berths most ports are made of, where no berth line runs out into open water (issue 21):

* ``quay_wall``: a straight quay wall 2.4-3.6 km long along the shore, the berth alongside it
  anywhere but its ends, heading either way (port or starboard side to), open sea off it;
* ``quay_gap``: the same wall with ships moored ahead and astern of the berth, the gap
  between them 1.3-1.6 ship lengths;
* ``quay_corner``: two quays meeting at an inside corner, the berth along one of them with
  its bow toward the corner (0.3-1 ship length from the other quay);
* ``river``: a river 300-450 m wide, straight or with a bend, running from the sea; the berth
  alongside a bank on a straight reach, ``side: either`` so that it heads into the current,
  which flows along the channel (either way, up to the given speed).

Feasible by construction for the default parameters and the ferry: the pre-berth point
(1.5 beams abeam) has open water astern along the quay for the approach and the line-up
turn; every channel is wide enough for the hull to turn about anywhere on its centreline;
the start lies in open sea.  The moored ships and the corner quay are obstacles: the lateral
leg between them must keep the berth margin.
"""

from __future__ import annotations

import math

import numpy as np
from shapely import affinity
from shapely.geometry import LineString, box

from ship_gnc_common import frames
from ship_guidance.harbour_generator import GeneratedHarbour, HullSpec, _feature

ALONGSIDE_KINDS = ("quay_wall", "quay_gap", "quay_corner", "river")


def _document(seed: int, kind: str, features: list[dict]) -> dict:
    return {"type": "FeatureCollection", "name": f"generated_{seed}",
            "ship_gnc": {"frame": "local", "origin": {"lat_deg": 60.0, "lon_deg": 25.0},
                         "description": f"generated harbour, seed {seed}, berth {kind}"},
            "features": features}


def _turned(rng, geoms: list[tuple], start, berth):
    """Turn the whole layout by a random angle about the origin."""
    angle = float(rng.uniform(-180.0, 180.0))
    rot = math.radians(angle)

    def pose(p):
        c, s = math.cos(rot), math.sin(rot)
        return (c * p[0] - s * p[1], s * p[0] + c * p[1], frames.wrap_angle(p[2] + rot))

    feats = [_feature(affinity.rotate(g, angle, origin=(0.0, 0.0)), **props) for g, props in geoms]
    return feats, pose(start), pose(berth), rot


FERRY = HullSpec()


def generate_alongside(seed: int, hull: HullSpec = FERRY, kind: str | None = None,
                       current_mps: float = 0.0) -> tuple[GeneratedHarbour, dict]:
    """The alongside case of ``seed``: (the harbour, its disturbances for the scenario file).

    ``current_mps``: the largest current speed; a river case draws its speed up to it, along
    the channel either way (a wall case gets it along the wall)."""
    rng = np.random.default_rng(10_000 + seed)
    if kind is None:
        kind = ALONGSIDE_KINDS[int(rng.integers(len(ALONGSIDE_KINDS)))]
    if kind not in ALONGSIDE_KINDS:
        raise ValueError(f"kind must be one of {ALONGSIDE_KINDS}")
    L, B = hull.length_m, hull.beam_m
    gap = float(rng.uniform(2.0, 6.0))
    off = 0.5 * B + hull.berth_margin_m + gap  # berth centreline from the quay
    geoms: list[tuple] = []
    side = None
    along_yaw = 0.0  # the quay's direction at the berth (local, before the turn)
    if kind in ("quay_wall", "quay_gap", "quay_corner"):
        half = float(rng.uniform(1200.0, 1800.0))
        shore = box(-half, 0.0, half, 1500.0)
        quay = LineString([(-half, 0.0), (half, 0.0)])
        east = bool(rng.integers(2))
        if kind == "quay_corner":
            xc = float(rng.uniform(200.0, 800.0))  # the corner quay runs south from the wall at x = xc
            depth = float(rng.uniform(400.0, 700.0))
            shore = shore.union(box(xc, -depth, half, 0.0))
            quay = LineString([(-half, 0.0), (xc, 0.0), (xc, -depth)])
            east = True  # bow toward the corner
            x = xc - 0.5 * L - hull.berth_margin_m - float(rng.uniform(0.3, 1.0)) * L
        else:
            x = float(rng.uniform(-half + 3.5 * L, half - 3.5 * L))
        yaw = 0.0 if east else math.pi
        berth = (x, -off, yaw)
        geoms.append((shore, {"kind": "land", "name": "shore"}))
        geoms.append((quay, {"kind": "quay", "name": "quay wall"}))
        if kind == "quay_gap":
            space = float(rng.uniform(1.3, 1.6)) * L  # the gap between the moored ships
            for k, sign in enumerate((-1.0, 1.0)):
                lm, bm = float(rng.uniform(140.0, 200.0)), float(rng.uniform(20.0, 30.0))
                ym = 1.0 + float(rng.uniform(0.0, 2.0))  # fendered off the wall
                x0 = x + sign * 0.5 * space
                x1 = x0 + sign * lm
                ship = box(min(x0, x1), -(ym + bm), max(x0, x1), -ym)
                geoms.append((ship, {"kind": "obstacle", "name": f"moored ship {k}"}))
        start_xy = (float(rng.uniform(-2000.0, 2000.0)), float(rng.uniform(-3500.0, -2200.0)))
    else:  # river
        width = float(rng.uniform(300.0, 450.0))
        length = float(rng.uniform(4000.0, 6000.0))
        bend = bool(rng.integers(2))
        reach = float(rng.uniform(1500.0, 2500.0))  # the straight reach from the mouth (x = 0)
        pts = [(-200.0, 0.0), (reach, 0.0)]
        if bend:
            turn = math.radians(float(rng.uniform(30.0, 70.0))) * (1.0 if rng.integers(2) else -1.0)
            radius = float(rng.uniform(800.0, 1500.0))
            for a in np.linspace(0.0, turn, 12)[1:]:
                pts.append((reach + radius * math.sin(abs(a)), math.copysign(radius * (1.0 - math.cos(a)), turn)))
            ex, ey = pts[-1]
            pts.append((ex + (length - reach) * math.cos(turn), ey + (length - reach) * math.sin(turn)))
        else:
            pts.append((length, 0.0))
        centre = LineString(pts)
        channel = centre.buffer(0.5 * width, cap_style="flat")
        land = box(0.0, -3000.0, length + 2500.0, 3000.0).difference(channel)
        geoms.append((land, {"kind": "land", "name": "river banks"}))
        north = bool(rng.integers(2))
        x = float(rng.uniform(600.0 + 2.0 * L, reach - 1.5 * L))
        bank_y = 0.5 * width if north else -0.5 * width
        y = bank_y - off if north else bank_y + off
        geoms.append((LineString([(x - 1.5 * L, bank_y), (x + 1.5 * L, bank_y)]),
                      {"kind": "quay", "name": "river quay"}))
        berth = (x, y, 0.0 if rng.integers(2) else math.pi)
        side = "either"
        start_xy = (float(rng.uniform(-2500.0, -1200.0)), float(rng.uniform(-1500.0, 1500.0)))
    start = (*start_xy, float(rng.uniform(-math.pi, math.pi)))
    features, start, berth, rot = _turned(rng, geoms, start, berth)
    disturbances: dict = {}
    if current_mps > 0.0:
        speed = float(rng.uniform(0.5, 1.0)) * current_mps if kind == "river" else current_mps
        toward_enu = rot + along_yaw + (0.0 if rng.integers(2) else math.pi)
        toward = math.degrees(frames.enu_yaw_to_ned_heading(toward_enu)) % 360.0
        disturbances["current"] = {"speed_mps": round(speed, 3), "set_toward_deg": round(toward, 2)}
    harbour = GeneratedHarbour(seed=seed, kind=kind, geojson=_document(seed, kind, features), start=start,
                               berth=berth, approach="ahead", approach_length_m=hull.approach_distance_m,
                               feasible=True, expected_refusal="", side=side)
    return harbour, disturbances


def generate_fjord(seed: int, length_m: float, hull: HullSpec = FERRY) -> GeneratedHarbour:
    """A long fjord (``length_m``, 20-50 km) for planning on large maps: a winding channel 500-1800 m
    wide with one to three narrows 2.2-3 full-turn diameters wide (a hull passes, and turns
    anywhere on the centreline), islands in the wide reaches, and an alongside berth on a bank at
    the inner end; the start in open sea off the mouth."""
    rng = np.random.default_rng(20_000 + seed)
    L, B = hull.length_m, hull.beam_m
    room = hull.turn_room_m
    n = max(int(length_m / 2500.0), 4)
    heading, x, y = 0.0, 0.0, 0.0
    pts = [(-1000.0, 0.0), (0.0, 0.0)]
    for _ in range(n):
        heading = float(np.clip(heading + rng.uniform(-0.5, 0.5), -1.0, 1.0))
        step = length_m / n
        x, y = x + step * math.cos(heading), y + step * math.sin(heading)
        pts.append((x, y))
    centre = LineString(pts)
    widths = rng.uniform(500.0, 1800.0, len(pts) - 1)
    narrows = rng.choice(np.arange(1, len(pts) - 2), size=int(rng.integers(1, 4)), replace=False)
    widths[narrows] = rng.uniform(2.2, 3.0, len(narrows)) * 2.0 * room
    parts = [LineString([a, b]).buffer(0.5 * w, cap_style="round") for a, b, w in zip(pts[:-1], pts[1:], widths)]
    channel = parts[0]
    for p in parts[1:]:
        channel = channel.union(p)
    minx, miny, maxx, maxy = centre.bounds
    land = box(0.0, miny - 3000.0, maxx + 3000.0, maxy + 3000.0).difference(channel)
    geoms: list[tuple] = [(land, {"kind": "land", "name": "fjord shores"})]
    # islands in the wide reaches, keeping two full-turn diameters from the shores
    for k, (a, b, w) in enumerate(zip(pts[1:-1], pts[2:], widths[1:])):
        if w < 1400.0 or rng.uniform() < 0.5:
            continue
        cx, cy = 0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])
        island = box(cx - 120.0, cy - 80.0, cx + 120.0, cy + 80.0)
        if island.buffer(2.0 * room).within(channel):
            geoms.append((island, {"kind": "land", "name": f"island {k}"}))
    # the berth: alongside the north bank of the last reach, bow toward the fjord's head
    a, b = np.array(pts[-2]), np.array(pts[-1])
    d = (b - a) / np.hypot(*(b - a))
    normal = np.array([-d[1], d[0]])
    mid = a + 0.4 * (b - a)
    bank = mid + 0.5 * widths[-1] * normal
    gap = float(rng.uniform(2.0, 6.0))
    xy = bank - (0.5 * B + hull.berth_margin_m + gap) * normal
    yaw = math.atan2(d[1], d[0])
    geoms.append((LineString([bank - 1.5 * L * d, bank + 1.5 * L * d]), {"kind": "quay", "name": "fjord quay"}))
    start = (float(rng.uniform(-6000.0, -3000.0)), float(rng.uniform(-4000.0, 4000.0)),
             float(rng.uniform(-math.pi, math.pi)))
    features = [_feature(g, **props) for g, props in geoms]
    return GeneratedHarbour(seed=seed, kind="fjord", geojson=_document(seed, "fjord", features), start=start,
                            berth=(float(xy[0]), float(xy[1]), yaw), approach="ahead",
                            approach_length_m=hull.approach_distance_m, feasible=True, expected_refusal="")
