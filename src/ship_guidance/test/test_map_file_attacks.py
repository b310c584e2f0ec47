"""Randomized attacks on map files (issue 18, item 6): new attacks every run.

Hypothesis draws a fresh random seed each run (no example database: ``-p no:cacheprovider``
and ``database=None``; a failure prints its seed and the shrunk example, ``@seed`` replays
it) and mutates a valid map in three ways: a value anywhere in the document replaced by a
hostile one (wrong types, NaN and huge numbers, 10^400, surrogates, deep nesting, empty
containers), a key deleted or added, and the file's bytes damaged (truncated, a byte
flipped, NaN or a BOM inserted, another encoding).  Each attacked file goes through the one
checked loader (``harbour_map.load_map``) and the scenario loader (``scenario.load_scenario``)
that every consumer uses.  The rule, not cases: no traceback (only ConfigError leaves the
loaders), every refusal one line naming the file and a key, and a map that loads keeps
every feature (features in == classified).
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ship_gnc_common.errors import ConfigError
from ship_guidance.harbour_map import load_map
from ship_guidance.scenario import load_scenario

BASE = {
    "type": "FeatureCollection",
    "ship_gnc": {"frame": "local", "origin": {"lat_deg": 60.0, "lon_deg": 25.0}, "ignore": ["seamark:type"]},
    "features": [
        {"type": "Feature", "id": "way/1", "properties": {"kind": "land", "name": "mainland"},
         "geometry": {"type": "Polygon", "coordinates": [[[-3000, 500], [3000, 500], [3000, 2000], [-3000, 2000],
                                                          [-3000, 500]]]}},
        {"type": "Feature", "properties": {"man_made": "breakwater", "width": "12 m"},
         "geometry": {"type": "LineString", "coordinates": [[-800, -200], [-200, -200]]}},
        {"type": "Feature", "properties": {"kind": "quay", "name": "berth 1"},
         "geometry": {"type": "MultiLineString", "coordinates": [[[200, 480], [600, 480]], [[700, 480], [900, 480]]]}},
        {"type": "Feature", "properties": {"max_speed_mps": 3.0},
         "geometry": {"type": "Polygon", "coordinates": [[[-500, 0], [500, 0], [500, 400], [-500, 400], [-500, 0]]]}},
        {"type": "Feature", "properties": {"seamark:type": "buoy"},
         "geometry": {"type": "Point", "coordinates": [0, -500]}},
    ],
}
SCENARIO = """scenario:
  name: attacked
  map: map.geojson
  vessel: ropax_ferry
  start: {x_east_m: 0.0, y_north_m: -1500.0, heading_nautical_deg: 0.0}
  berth: {x_east_m: 400.0, y_north_m: 400.0, heading_nautical_deg: 90.0}
"""

HOSTILE_SCALARS = st.one_of(
    st.none(), st.booleans(), st.integers(min_value=-(10**30), max_value=10**30),
    st.sampled_from([10**400, -(10**400), 1e308, -1e308, 5e-324, 0, -0.0, 200_001.0, 181.0, -91.0]),
    st.floats(allow_nan=False, allow_infinity=False),
    st.text(max_size=20), st.sampled_from(["\ud800", "NaN", "Infinity", "land\u200b", "x" * 5000, "", "kind",
                                           "Polygon", "FeatureCollection", "wgs84", "local"]),
)
HOSTILE = st.recursive(HOSTILE_SCALARS, lambda inner: st.one_of(st.lists(inner, max_size=5),
                                                                st.dictionaries(st.text(max_size=8), inner,
                                                                                max_size=4)),
                       max_leaves=12)


def _paths(node: object, prefix: tuple = ()) -> list[tuple]:
    """Every path (keys and indices) to a value in the document, the root excluded."""
    out = []
    if isinstance(node, dict):
        for key, value in node.items():
            out.append((*prefix, key))
            out.extend(_paths(value, (*prefix, key)))
    elif isinstance(node, list):
        for index, value in enumerate(node):
            out.append((*prefix, index))
            out.extend(_paths(value, (*prefix, index)))
    return out


PATHS = _paths(BASE)


def _parent(doc: object, path: tuple) -> object:
    for step in path[:-1]:
        doc = doc[step]
    return doc


@st.composite
def attacked_document(draw) -> object:
    """BASE with one to three structural mutations."""
    doc = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(PATHS))
        try:
            parent = _parent(doc, path)
            parent[path[-1]]  # noqa: B018  (still there after an earlier mutation)
        except (KeyError, IndexError, TypeError):
            continue
        action = draw(st.sampled_from(["replace", "replace", "delete", "add", "nest", "duplicate"]))
        if action == "replace":
            parent[path[-1]] = draw(HOSTILE)
        elif action == "delete":
            del parent[path[-1]]
        elif action == "add" and isinstance(parent, dict):
            parent[draw(st.sampled_from(["kind", "coordinates", "ship_gnc", "bbox", "crs", "extra"]))] = draw(HOSTILE)
        elif action == "nest":
            value = parent[path[-1]]
            for _ in range(draw(st.sampled_from([1, 2, 50, 900]))):
                value = [value]
            parent[path[-1]] = value
        elif action == "duplicate" and isinstance(parent, list):
            parent.extend([parent[path[-1]]] * draw(st.integers(1, 3)))
    return doc


@st.composite
def attacked_bytes(draw) -> bytes:
    """A (possibly mutated) document's text, its bytes damaged."""
    try:
        text = json.dumps(draw(attacked_document()) if draw(st.booleans()) else BASE)
    except (ValueError, RecursionError):
        text = json.dumps(BASE)
    data = text.encode("utf-8", errors="surrogatepass")
    how = draw(st.sampled_from(["truncate", "flip", "insert", "encoding", "none"]))
    at = draw(st.integers(0, max(len(data) - 1, 0)))
    if how == "truncate":
        return data[:at]
    if how == "flip":
        return data[:at] + bytes([data[at] ^ (1 << draw(st.integers(0, 7)))]) + data[at + 1:]
    if how == "insert":
        junk = draw(st.sampled_from([b"NaN", b"-Infinity", b"\xef\xbb\xbf", b"\xff\xfe", b"\x00", b"[" * 5000,
                                     b"1e99999", b",", b"}", b"\"\\ud800\"", b"//c\n"]))
        return data[:at] + junk + data[at:]
    if how == "encoding":
        return text.encode(draw(st.sampled_from(["utf-16", "utf-32", "latin-1"])), errors="replace")
    return data


def _check_refusal(exc: ConfigError, path: Path) -> None:
    message = str(exc)
    assert "\n" not in message, message
    assert message.startswith(f"{path}: key '"), message
    assert exc.problem, message


def _features_in(data: bytes) -> int | None:
    try:
        doc = json.loads(data)
    except ValueError:
        return None
    return len(doc["features"]) if isinstance(doc, dict) and isinstance(doc.get("features"), list) else None


def _attack(data: bytes, folder: Path) -> None:
    map_file = folder / "map.geojson"
    map_file.write_bytes(data)
    (folder / "scenario.yaml").write_text(SCENARIO)
    try:
        harbour = load_map(map_file)
    except ConfigError as exc:
        _check_refusal(exc, map_file)
    else:
        assert sum(harbour.counts.values()) == _features_in(data), harbour.counts  # nothing dropped silently
    try:
        load_scenario(folder / "scenario.yaml")
    except ConfigError as exc:  # the map's refusal, or the scenario's (a berth on attacked land)
        assert "\n" not in str(exc) and str(exc).startswith((str(map_file), str(folder / "scenario.yaml")))


FUZZ = settings(max_examples=120, deadline=None, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow,
                                       HealthCheck.data_too_large])


@FUZZ
@given(doc=attacked_document())
def test_structural_attacks_on_a_map_file_are_refused_in_one_line_or_lose_nothing(tmp_path, doc):
    try:
        data = json.dumps(doc, allow_nan=True).encode("utf-8", errors="surrogatepass")
    except (ValueError, RecursionError):  # not representable as JSON text: nothing to attack with
        return
    _attack(data, tmp_path)


@FUZZ
@given(data=attacked_bytes())
def test_damaged_map_file_bytes_are_refused_in_one_line_or_lose_nothing(tmp_path, data):
    _attack(data, tmp_path)
