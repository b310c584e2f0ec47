"""Random harbours with berths whose feasibility is known by construction (seeded, local metres). No ROS.

A harbour is a mainland shore with a **basin** cut into it and a **pier** standing out of it,
a free-standing **wall** (breakwater) off the shore, a few **islands** in the open sea, quays
along the basin, the pier and the wall, and a harbour speed zone; the whole layout is turned
by a random angle.  One berth is chosen per harbour:

* ``basin_end``: at the end of the basin, bow to the end wall, approached ahead along the
  basin's axis (width 2-3 beams);
* ``basin_end_astern``: the same berth bow out, approached stern first from outside the mouth
  (contract 7);
* ``wall``: alongside the wall, on its sea or shore side, either heading: from the start the
  ship may have to turn up to 180 deg before it runs in along the wall;
* ``pier``: alongside the pier, heading to the shore;
* ``narrow_basin`` (infeasible): a basin end narrower than the hull plus twice the berth
  margin; the planner must refuse it naming the berth.

Feasible by construction (for the default guidance parameters and the given hull): every
water between features is at least two full-turn diameters wide, the berth line extended
behind the approach point reaches open water where any turn fits *within the slow zone*
(three ship lengths of the berth, where the berth margin applies: alongside a wall or pier
the line has only the berth margin), starts lie in open water with room to turn.  Islands
keep that room from everything.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import shapely
from shapely import affinity
from shapely.geometry import LineString, Point, Polygon, box, mapping

from ship_gnc_common import frames

KINDS = ("basin_end", "basin_end_astern", "wall", "pier", "narrow_basin")
FEASIBLE = {"basin_end": True, "basin_end_astern": True, "wall": True, "pier": True, "narrow_basin": False}


@dataclass(frozen=True)
class HullSpec:
    """What the construction needs of the ship and the planner (m)."""

    length_m: float = 180.0
    beam_m: float = 28.0
    safety_margin_m: float = 12.0
    berth_margin_m: float = 4.0
    approach_distance_m: float = 360.0

    @property
    def turn_room_m(self) -> float:
        """Clearance a point needs for any turn of the hull about it, with the safety margin."""
        half_l, half_b = 0.5 * self.length_m, 0.5 * self.beam_m
        return math.hypot(half_l, half_b) + self.safety_margin_m


@dataclass(frozen=True)
class GeneratedHarbour:
    """One generated scenario: the map (GeoJSON), poses (ENU, ROS yaw) and what to expect."""

    seed: int
    kind: str
    geojson: dict
    start: tuple[float, float, float]
    berth: tuple[float, float, float]
    approach: str  # ahead | astern
    approach_length_m: float
    feasible: bool
    expected_refusal: str  # a phrase the refusal names (the place) when infeasible
    side: str | None = None  # the berth's side key (port | starboard | either), None: as its heading says

    def scenario(self, map_file: str, vessel: str = "ropax_ferry", time_limit_s: float | None = None) -> dict:
        """A scenario file's content (nautical headings) for ``ship-gnc run`` / the direct runner."""

        def pose(p):
            return {"x_east_m": round(p[0], 3), "y_north_m": round(p[1], 3),
                    "heading_nautical_deg": round(math.degrees(frames.enu_yaw_to_ned_heading(p[2])) % 360.0, 4)}

        body = {"name": f"generated_{self.seed}_{self.kind}", "map": map_file, "vessel": vessel,
                "start": pose(self.start), "berth": pose(self.berth)}
        if self.side is not None:
            body["berth"]["side"] = self.side
        if self.approach != "ahead":  # the guidance parameters (a berth's own keys: contract 7)
            body["guidance"] = {"approach": self.approach, "approach_distance_m": round(self.approach_length_m, 3)}
        if time_limit_s is not None:
            body["limits"] = {"time_s": float(time_limit_s)}
        return {"scenario": body}


def _feature(geom, **props) -> dict:
    return {"type": "Feature", "properties": props, "geometry": mapping(geom)}


def generate(seed: int, hull: HullSpec = HullSpec(), kind: str | None = None) -> GeneratedHarbour:
    """The harbour of ``seed``; ``kind`` forces the berth type (default: from the seed, 1 in 12 infeasible)."""
    rng = np.random.default_rng(seed)
    if kind is None:
        kind = "narrow_basin" if seed % 12 == 11 else ("basin_end", "basin_end_astern", "wall", "pier", "wall")[
            int(rng.integers(5))]
    if kind not in KINDS:
        raise ValueError(f"kind must be one of {KINDS}")
    L, B = hull.length_m, hull.beam_m
    room = hull.turn_room_m
    gap = float(rng.uniform(2.0, 6.0))  # beyond the berth margin, off the quay
    off = 0.5 * B + hull.berth_margin_m + gap  # berth centreline from its quay

    # basin in the shore (mouth at y = 0, opening south)
    xb = float(rng.uniform(-2200.0, -1600.0))
    narrow = kind == "narrow_basin"
    if narrow:
        width = B + 2.0 * (hull.berth_margin_m - float(rng.uniform(1.0, 3.0)))
    else:
        width = B + 2.0 * (hull.safety_margin_m + float(rng.uniform(4.0, 16.0)))
    length = float(rng.uniform(L + 150.0, 2.5 * L))
    basin = box(xb - 0.5 * width, -1.0, xb + 0.5 * width, length)
    # pier out of the shore
    xp = float(rng.uniform(-600.0, 0.0))
    pier_len = float(rng.uniform(500.0, 800.0))
    pier = box(xp - 20.0, -pier_len, xp + 20.0, 1.0)
    # wall off the shore
    yw = float(rng.uniform(-1500.0, -1300.0))
    xw0 = float(rng.uniform(700.0, 1000.0))
    xw1 = xw0 + float(rng.uniform(1000.0, 1400.0))
    wall = box(xw0, yw, xw1, yw + 40.0)
    mainland = box(-3500.0, 0.0, 3500.0, 1500.0).difference(basin).union(pier)
    quays = [LineString([(xb - 0.5 * width, 0.0), (xb - 0.5 * width, length)]),
             LineString([(xb - 0.5 * width, length), (xb + 0.5 * width, length)]),
             LineString([(xb + 0.5 * width, length), (xb + 0.5 * width, 0.0)]),
             LineString([(xp + 20.0, -pier_len), (xp + 20.0, 0.0)]),
             LineString([(xp - 20.0, -pier_len), (xp - 20.0, 0.0)]),
             LineString([(xw0, yw), (xw1, yw)]), LineString([(xw0, yw + 40.0), (xw1, yw + 40.0)])]

    approach, approach_length = "ahead", hull.approach_distance_m
    if kind in ("basin_end", "narrow_basin"):
        yb = length - 0.5 * L - hull.berth_margin_m - gap
        berth = (xb, yb, math.pi / 2)
        line = LineString([(xb, yb), (xb, yb - 3000.0)])
        expected = "the berth"
    elif kind == "basin_end_astern":
        yb = length - 0.5 * L - hull.berth_margin_m - gap
        berth = (xb, yb, -math.pi / 2)  # bow out; the stern to the basin end
        approach = "astern"
        approach_length = yb + room + 20.0  # the approach point outside the mouth, with room to turn
        line = LineString([(xb, yb), (xb, -approach_length - room)])
        expected = ""
    elif kind == "wall":
        sea_side = bool(rng.integers(2))
        y = yw - off if sea_side else yw + 40.0 + off
        east = bool(rng.integers(2))
        if east:  # heading east: berth near the west end, the berth line runs out past it
            x = xw0 + 0.5 * L + float(rng.uniform(30.0, 250.0))
            berth = (x, y, 0.0)
            line = LineString([(x, y), (xw0 - 800.0, y)])
        else:
            x = xw1 - 0.5 * L - float(rng.uniform(30.0, 250.0))
            berth = (x, y, math.pi)
            line = LineString([(x, y), (xw1 + 800.0, y)])
        expected = ""
    else:  # pier: east side, heading to the shore
        x = xp + 20.0 + off
        # the slow zone (3 ship lengths, where the berth margin applies) reaches past the pier head
        y = float(rng.uniform(-pier_len + 0.5 * L + 30.0, min(-0.5 * L - 60.0, -pier_len + 3.0 * L - room - 20.0)))
        berth = (x, y, math.pi / 2)
        line = LineString([(x, y), (x, -pier_len - 1200.0)])
        expected = ""

    # start in open sea, then islands that keep the turning room from everything
    start_xy = (float(rng.uniform(-2500.0, 2500.0)), float(rng.uniform(-3600.0, -3000.0)))
    start = (*start_xy, float(rng.uniform(-math.pi, math.pi)))
    keep_out = shapely.union_all([mainland.buffer(2.0 * room), wall.buffer(2.0 * room), line.buffer(2.0 * room),
                                  Point(start_xy).buffer(2.0 * room)])
    islands: list[Polygon] = []
    for _ in range(int(rng.integers(0, 5))):
        for _attempt in range(20):
            cx, cy = float(rng.uniform(-3000.0, 3000.0)), float(rng.uniform(-3400.0, -1700.0))
            w, h = float(rng.uniform(80.0, 400.0)), float(rng.uniform(80.0, 400.0))
            island = affinity.rotate(box(cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2), float(rng.uniform(0, 90)))
            if island.intersects(keep_out) or any(island.distance(o) < 2.0 * room for o in islands):
                continue
            islands.append(island)
            break
    zone = box(-3500.0, -1000.0, 3500.0, 0.0).union(basin)  # harbour speed limit in the inner harbour

    angle = float(rng.uniform(-180.0, 180.0))
    rot = math.radians(angle)

    def turn(geom):
        return affinity.rotate(geom, angle, origin=(0.0, 0.0))

    def turn_pose(p):
        c, s = math.cos(rot), math.sin(rot)
        return (c * p[0] - s * p[1], s * p[0] + c * p[1], frames.wrap_angle(p[2] + rot))

    features = [_feature(turn(mainland), kind="land", name="mainland (with basin and pier)"),
                _feature(turn(wall), kind="land", name="wall")]
    features += [_feature(turn(g), kind="land", name=f"island {k}") for k, g in enumerate(islands)]
    features += [_feature(turn(q), kind="quay", name=f"quay {k}") for k, q in enumerate(quays)]
    features.append(_feature(turn(zone), kind="speed_zone", name="inner harbour limit", max_speed_mps=2.0))
    doc = {"type": "FeatureCollection", "name": f"generated_{seed}",
           "ship_gnc": {"frame": "local", "origin": {"lat_deg": 60.0, "lon_deg": 25.0},
                        "description": f"generated harbour, seed {seed}, berth {kind}"},
           "features": features}
    return GeneratedHarbour(seed=seed, kind=kind, geojson=doc, start=turn_pose(start), berth=turn_pose(berth),
                            approach=approach, approach_length_m=approach_length, feasible=FEASIBLE[kind],
                            expected_refusal=expected)


def speed_zones_of(doc: dict) -> tuple[tuple[shapely.Geometry, float], ...]:
    """The speed-zone polygons of a generated map (``max_speed_mps``), as contract 4 describes them."""
    out = []
    for f in doc["features"]:
        value = (f.get("properties") or {}).get("max_speed_mps")
        if value is not None and f["geometry"]["type"] in ("Polygon", "MultiPolygon"):
            out.append((shapely.geometry.shape(f["geometry"]), float(value)))
    return tuple(out)
