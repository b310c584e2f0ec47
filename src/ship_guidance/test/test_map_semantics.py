"""Map semantics: every feature is land, quay, speed zone or explicitly ignored (issue 18).

Named attacks (the ``landuse`` land property, ``kind: lava``, a raw OpenStreetMap export) and
a seeded generator of hostile and odd maps: each run draws new maps from a seed taken from
the clock and printed (``MAP_SEED=<n>`` replays one), and asserts the rules, not cases: no
feature lost silently (features in == classified + ignored-and-listed), and every refusal one
line naming the file, the feature (index) and the key.
"""

from __future__ import annotations

import json
import os
import random
import time

import pytest
import shapely
from shapely.geometry import LineString, Point, box, mapping

from ship_gnc_common.errors import ConfigError
from ship_guidance.harbour_map import load_map, map_from_geojson
from ship_guidance.map_features import DEFAULT_LINE_WIDTH_M, IGNORED, LAND, QUAY, SPEED_ZONE

SEED = int(os.environ.get("MAP_SEED", time.time_ns() % 2**32))


def collection(features, frame="local", **meta):
    doc = {"type": "FeatureCollection", "features": json.loads(json.dumps(features))}
    if frame is not None:
        doc["ship_gnc"] = {"frame": frame, "origin": {"lat_deg": 60.0, "lon_deg": 25.0}, **meta}
    return doc


def feature(geom, **props):
    return {"type": "Feature", "properties": props, "geometry": mapping(geom)}


def test_landuse_land_property_keeps_land_tagged_otherwise():
    """The attack: ``land_property: landuse`` dropped the mainland (kind: land), a breakwater
    (man_made) and the quay; now the scenario's rule only adds land."""
    doc = collection([feature(box(0, 0, 1000, 100), kind="land", name="mainland"),
                      feature(LineString([(500, 200), (500, 600)]), man_made="breakwater", name="breakwater"),
                      feature(box(800, 800, 850, 850), landuse="industrial", name="yard"),
                      feature(LineString([(0, 100), (200, 100)]), kind="quay", name="quay")])
    harbour = map_from_geojson(doc, "attack", land_property="landuse", land_values=("residential",))
    assert harbour.counts == {LAND: 3, QUAY: 1, SPEED_ZONE: 0, IGNORED: 0}
    assert harbour.land.covers(Point(500, 400))  # the breakwater line is an obstacle now
    assert harbour.land.covers(Point(500 + 0.45 * DEFAULT_LINE_WIDTH_M, 400))
    assert not harbour.land.covers(Point(500 + 0.55 * DEFAULT_LINE_WIDTH_M, 400))
    assert harbour.land.covers(Point(100, 50)) and harbour.land.covers(Point(825, 825))


def test_mistyped_kind_is_an_error_naming_the_feature_and_key(tmp_path):
    doc = collection([feature(box(0, 0, 100, 100), kind="land", name="bank"),
                      feature(box(200, 0, 300, 100), kind="lava", name="east bank")])
    path = tmp_path / "lava.geojson"
    path.write_text(json.dumps(doc))
    with pytest.raises(ConfigError) as info:
        load_map(path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message
    assert "features[1]" in info.value.key and "east bank" in info.value.key and info.value.key.endswith(".kind")
    assert "lava" in message


def test_unclassified_feature_is_an_error_or_ignored_and_listed_with_a_rule():
    doc = collection([feature(box(0, 0, 100, 100), kind="land"),
                      feature(LineString([(0, 200), (500, 200)]), highway="primary", name="road")])
    with pytest.raises(ConfigError, match=r"not classified") as info:
        map_from_geojson(doc, "roads")
    assert "features[1]" in info.value.key and "road" in info.value.key
    harbour = map_from_geojson(doc, "roads", ignore=("highway",))
    assert harbour.counts[IGNORED] == 1 and "features[1]" in harbour.ignored[0] and "highway" in harbour.ignored[0]
    assert "1 ignored" in harbour.summary() and "features[1]" in harbour.summary()
    doc["ship_gnc"]["ignore"] = ["highway=primary"]  # the map's own rule, by value
    assert map_from_geojson(doc, "roads").counts[IGNORED] == 1
    doc["ship_gnc"]["ignore"] = ["highway=motorway"]
    with pytest.raises(ConfigError, match="not classified"):
        map_from_geojson(doc, "roads")


def test_raw_osm_export_is_wgs84_with_its_origin_derived():
    """RFC 7946 (no ship_gnc member): WGS84 by definition, OSM tags out of the box, the sea
    listed as ignored, a pier as a line, a quay as a multi-part line."""
    ring = [[24.95, 60.15], [24.96, 60.15], [24.96, 60.155], [24.95, 60.155], [24.95, 60.15]]
    doc = {"type": "FeatureCollection", "features": [
        {"type": "Feature", "id": "way/1", "properties": {"natural": "coastline"},
         "geometry": {"type": "Polygon", "coordinates": [ring]}},
        {"type": "Feature", "id": "way/2", "properties": {"place": "islet", "name": "Luoto"},
         "geometry": {"type": "Polygon", "coordinates": [[[24.97, 60.14], [24.971, 60.14], [24.971, 60.141],
                                                          [24.97, 60.14]]]}},
        {"type": "Feature", "id": "way/3", "properties": {"man_made": "pier", "width": "12 m"},
         "geometry": {"type": "LineString", "coordinates": [[24.955, 60.15], [24.955, 60.148]]}},
        {"type": "Feature", "id": "way/4", "properties": {"man_made": "quay"},
         "geometry": {"type": "MultiLineString", "coordinates": [[[24.951, 60.1499], [24.953, 60.1499]],
                                                                 [[24.957, 60.1499], [24.959, 60.1499]]]}},
        {"type": "Feature", "id": "way/5", "properties": {"natural": "water"},
         "geometry": {"type": "Polygon", "coordinates": [[[24.94, 60.14], [24.98, 60.14], [24.98, 60.145],
                                                          [24.94, 60.14]]]}},
        {"type": "Feature", "id": "rel/6", "properties": {"building": "yes"},
         "geometry": {"type": "Polygon", "coordinates": [[[24.952, 60.152], [24.953, 60.152], [24.953, 60.153],
                                                          [24.952, 60.152]]]}},
    ]}
    harbour = map_from_geojson(doc, "osm.geojson")
    assert harbour.counts == {LAND: 4, QUAY: 1, SPEED_ZONE: 0, IGNORED: 1}
    assert len(harbour.quays) == 2  # the multi-part quay line: one quay per part
    assert harbour.origin.lon_deg == pytest.approx(24.96) and harbour.origin.lat_deg == pytest.approx(60.1475)
    assert "way/5" in harbour.ignored[0] and "the sea" in harbour.ignored[0]
    x0, _, x1, _ = harbour.land.intersection(box(-1000, 100, 1000, 150)).bounds
    assert x1 - x0 == pytest.approx(12.0, abs=0.01)  # the pier's own width tag


@pytest.mark.parametrize(("props", "gtype_geom", "needle"), [
    ({"kind": "quay"}, box(0, 0, 10, 10), "a quay"),
    ({"kind": "speed_zone"}, box(0, 0, 10, 10), "max_speed_mps"),
    ({"kind": "land", "max_speed_mps": 2.0}, box(0, 0, 10, 10), "one thing"),
    ({"natural": "rock"}, Point(5, 5), "no size"),
    ({"man_made": "pier", "width": "wide"}, LineString([(0, 0), (0, 50)]), "width"),
    ({"man_made": "pier", "width": 1e9}, LineString([(0, 0), (0, 50)]), "width"),
    ({"kind": 3}, box(0, 0, 10, 10), "kind"),
])
def test_class_must_fit_the_geometry(props, gtype_geom, needle):
    doc = collection([feature(box(100, 100, 200, 200), kind="land"), feature(gtype_geom, **props)])
    with pytest.raises(ConfigError, match=needle) as info:
        map_from_geojson(doc, "bad")
    assert info.value.key.startswith("features[1]")


def test_bad_ignore_rules_are_refused():
    doc = collection([feature(box(0, 0, 10, 10), kind="land")], ignore=["=x"])
    with pytest.raises(ConfigError, match="ignore rule") as info:
        map_from_geojson(doc, "rules")
    assert info.value.key == "ship_gnc.ignore"


# ---- the generator ---------------------------------------------------------------------------

KEYS = ["kind", "natural", "place", "man_made", "landuse", "building", "highway", "seamark:type", "name",
        "max_speed_mps", "width", "Kind", "KIND", "landuse ", "kind\u200b"]
VALUES = ["land", "obstacle", "quay", "speed_zone", "ignore", "lava", "coastline", "bare_rock", "island", "islet",
          "breakwater", "pier", "quay", "groyne", "water", "bay", "sea", "residential", "yes", "no", "", "LAND",
          "land ", 0, 1.5, -3.0, True, None, [], {}, "12", "12 m", "1e9", "nan"]


def _geometry(rng: random.Random) -> shapely.Geometry:
    x, y = rng.uniform(-2000, 2000), rng.uniform(-2000, 2000)
    size = rng.choice([1e-3, 1.0, 30.0, 300.0])
    pick = rng.randrange(7)
    if pick == 0:
        return box(x, y, x + size, y + size * rng.uniform(0.2, 3.0))
    if pick == 1:
        return shapely.MultiPolygon([box(x, y, x + size, y + size), box(x + 2 * size, y, x + 3 * size, y + size)])
    if pick == 2:
        return LineString([(x, y), (x + size, y + rng.uniform(-size, size))])
    if pick == 3:
        return shapely.MultiLineString([[(x, y), (x + size, y)], [(x, y + size), (x + size, y + 2 * size)]])
    if pick == 4:
        return LineString([(x, y), (x + size, y), (x + size, y + size), (x, y)])  # a closed ring as a line
    if pick == 5:
        return Point(x, y)
    return shapely.MultiPoint([(x, y), (x + size, y)])


GOOD = [({"kind": "land"}, "area"), ({"kind": "obstacle"}, "area"), ({"natural": "coastline"}, "line"),
        ({"natural": "bare_rock"}, "area"), ({"place": "islet"}, "area"), ({"man_made": "pier"}, "line"),
        ({"man_made": "breakwater", "width": "25"}, "line"), ({"man_made": "groyne"}, "ring"),
        ({"landuse": "port"}, "area"), ({"building": "yes"}, "area"), ({"kind": "quay"}, "line"),
        ({"man_made": "quay"}, "multiline"), ({"kind": "speed_zone", "max_speed_mps": 2.0}, "area"),
        ({"max_speed_mps": 4.0}, "area"), ({"natural": "water"}, "area"), ({"kind": "ignore"}, "point"),
        ({"highway": "primary"}, "line"), ({"seamark:type": "buoy"}, "point")]


def _shaped(rng: random.Random, shape: str) -> shapely.Geometry:
    x, y, size = rng.uniform(-2000, 2000), rng.uniform(-2000, 2000), rng.uniform(5.0, 300.0)
    return {"area": box(x, y, x + size, y + size), "line": LineString([(x, y), (x + size, y + size / 3)]),
            "ring": LineString([(x, y), (x + size, y), (x + size, y + size), (x, y)]), "point": Point(x, y),
            "multiline": shapely.MultiLineString([[(x, y), (x + size, y)], [(x, y + size), (x + size, y + size)]]),
            }[shape]


def _hostile_map(rng: random.Random) -> tuple[dict, tuple[str, ...], str, tuple[str, ...]]:
    """A map of mostly well-formed features (so most maps load and the count is checked) with
    hostile ones mixed in: random keys and values, near-miss keys, odd geometry and ids."""
    features = [feature(box(-5000, -5000, -4000, -4000), kind="land", name="anchor")] if rng.random() < 0.8 else []
    hostile = rng.random() < 0.4  # this map gets hostile features; the others only odd but valid ones
    for index in range(rng.randint(0, 12)):
        if hostile and rng.random() < 0.3:
            props = {rng.choice(KEYS): rng.choice(VALUES) for _ in range(rng.randint(0, 4))}
            if rng.random() < 0.3:
                props["max_speed_mps"] = rng.choice([1.0, 0.0, -1.0, 1e9, "2", True])
            geom = _geometry(rng)
        else:
            props, shape = rng.choice(GOOD)
            props = dict(props)
            if rng.random() < 0.3:
                props["name"] = rng.choice(["Luoto", "", "\u0000", "x" * 300, "Kustaanmiekka"])
            geom = _shaped(rng, shape)
        f = feature(geom, **props)
        if rng.random() < 0.2:
            f["id"] = rng.choice([index, f"way/{index}", None, [1]])
        features.append(f)
    ignore = tuple(rng.sample(["highway", "seamark:type", "natural=water", "name", "kind=lava", "landuse"],
                              rng.randint(0, 3)))
    land_property = rng.choice(["kind", "landuse", "natural", "name"])
    land_values = tuple(rng.sample(["land", "residential", "coastline", "rock", "lava"], rng.randint(1, 3)))
    return collection(features), ignore, land_property, land_values


@pytest.mark.parametrize("case", range(300))
def test_generated_hostile_maps_lose_no_feature_silently(case):
    seed = SEED + case
    print(f"MAP_SEED={SEED} case {case} (rerun with MAP_SEED={SEED})")
    rng = random.Random(seed)
    doc, ignore, land_property, land_values = _hostile_map(rng)
    try:
        harbour = map_from_geojson(doc, f"generated {seed}", land_property, land_values, ignore)
    except ConfigError as exc:
        message = str(exc)
        assert "\n" not in message and message.startswith(f"generated {seed}: key '")
        assert exc.key and exc.problem
        if exc.key.startswith("features["):  # a feature's problem names the feature's index
            index = int(exc.key[len("features["):].split("]")[0])
            assert 0 <= index < len(doc["features"])
        return
    assert sum(harbour.counts.values()) == len(doc["features"]), harbour.counts
    assert len(harbour.ignored) == harbour.counts[IGNORED]
    listed = [entry.split(":")[0].split(" ")[0] for entry in harbour.ignored]
    assert len(set(listed)) == len(listed)  # each ignored feature listed once, by index
    if harbour.counts[LAND]:
        assert harbour.land.area > 0.0
    assert len(harbour.quays) >= harbour.counts[QUAY]
    assert len(harbour.speed_zones) >= harbour.counts[SPEED_ZONE]
