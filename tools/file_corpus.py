"""A corpus of corrupted scenario, map, vessel and study files, generated from the repository's
own files, and a bounded runner that puts each through ``ship-gnc run``'s check path.

Used by ``src/ship_gnc_run/test/test_corrupted_files.py`` and ``bench/corrupted_files.py``.  Each case writes
its files into its own directory; :func:`run_corpus` checks every case in a child process
(one for all cases, restarted after a hang) with a per-case wall-time bound and an address
space limit, so that a hang or a memory explosion is observed and counted instead of taking
the test down.  Outcomes: ``refused`` (one :class:`ConfigError`), ``accepted``,
``traceback`` (any other exception), ``hang`` (no answer within the bound).
"""

from __future__ import annotations

import copy
import json
import math
import os
import selectors
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config"
CASE_TIMEOUT_S = 30.0  # a check takes < 1 s; only a hang (or a machine far too loaded) reaches this
MEMORY_LIMIT_BYTES = 2 << 30  # the child's address space beyond its imports: an explosion is a MemoryError


@dataclass
class Case:
    """One corrupted (or, for a control, valid) input."""

    name: str
    kind: str  # scenario | map | vessel | study
    damaged: str  # file name of the damaged file inside the case directory
    write: Callable[[Path], None]  # writes the case's files into the directory
    needle: str = ""  # must appear in the error (a key or a phrase)
    valid: bool | None = False  # True: a control, must be accepted; None: a random edit, either


@dataclass
class Result:
    case: Case
    outcome: str  # refused | accepted | traceback | hang
    message: str = ""
    seconds: float = 0.0

    @property
    def wrong(self) -> str:
        """Why this result is wrong ('' when right)."""
        if self.outcome in ("traceback", "hang"):
            return self.outcome
        if self.case.valid:
            return "" if self.outcome == "accepted" else "refused wrongly"
        if self.outcome == "accepted":
            return "" if self.case.valid is None else "accepted wrongly"
        if "\n" in self.message:
            return "multi-line error"
        if self.case.damaged not in self.message:
            return "error does not name the file"
        if self.case.needle and self.case.needle not in self.message:
            return f"error does not name {self.case.needle!r}"
        return ""


@dataclass
class Counts:
    cases: int = 0
    tracebacks: int = 0
    hangs: int = 0
    accepted_wrongly: int = 0
    refused_wrongly: int = 0
    random_edits: int = 0
    multi_line: int = 0
    unnamed: int = 0
    slowest_s: float = 0.0
    by_kind: dict[str, int] = field(default_factory=dict)

    @classmethod
    def of(cls, results: list[Result]) -> Counts:
        c = cls(cases=len(results))
        for r in results:
            c.by_kind[r.case.kind] = c.by_kind.get(r.case.kind, 0) + 1
            c.random_edits += r.case.valid is None
            c.slowest_s = max(c.slowest_s, r.seconds)
            why = r.wrong
            c.tracebacks += why == "traceback"
            c.hangs += why == "hang"
            c.accepted_wrongly += why == "accepted wrongly"
            c.refused_wrongly += why == "refused wrongly"
            c.multi_line += why == "multi-line error"
            c.unnamed += why.startswith("error does not name")
        return c


# ---- base files ---------------------------------------------------------------------------

def _base_scenario(map_file: str, vessel: str = "ropax_ferry") -> dict:
    doc = yaml.safe_load((CONFIG / "scenarios" / "south_harbour.yaml").read_text())
    doc["scenario"]["map"] = map_file
    doc["scenario"]["vessel"] = vessel
    return doc


BASE_MAP = json.loads((CONFIG / "maps" / "helsinki_south_harbour.geojson").read_text())
BASE_MAP_FILE = str(CONFIG / "maps" / "helsinki_south_harbour.geojson")
FERRY_TEXT = (CONFIG / "vessels" / "ropax_ferry.yaml").read_text()
BIG_ISLAND = max(range(len(BASE_MAP["features"])),
                 key=lambda i: len(json.dumps(BASE_MAP["features"][i]["geometry"]))
                 if BASE_MAP["features"][i]["geometry"]["type"] == "Polygon" else -1)


def _set(doc: dict, dotted: str, value: object) -> dict:
    """``doc`` with the value at a dotted path (``a.b[2].c``) replaced (created if missing)."""
    doc = copy.deepcopy(doc)
    node = doc
    parts = _parts(dotted)
    for part in parts[:-1]:
        if isinstance(part, str) and part not in node:
            node[part] = {}
        node = node[part]
    node[parts[-1]] = value
    return doc


def _delete(doc: dict, dotted: str) -> dict:
    doc = copy.deepcopy(doc)
    node = doc
    parts = _parts(dotted)
    for part in parts[:-1]:
        node = node[part]
    del node[parts[-1]]
    return doc


def _parts(dotted: str) -> list:
    out: list = []
    for piece in dotted.split("."):
        while "[" in piece:
            head, _, rest = piece.partition("[")
            if head:
                out.append(head)
            index, _, piece = rest.partition("]")
            out.append(int(index))
        if piece:
            out.append(piece)
    return out


def _yaml_text(doc: object) -> str:
    """YAML that keeps NaN/inf and large ints as YAML spells them."""
    return yaml.safe_dump(doc, sort_keys=False, allow_unicode=True)


ALIAS_BOMB = "\n".join(["a0: &a0 [lol, lol, lol, lol, lol, lol, lol, lol, lol]"]
                       + [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]" for i in range(1, 9)])
# the same with fewer aliases that each double the size: under the alias budget, over the size one
DOUBLING_BOMB = "\n".join(["b0: &b0 [" + ", ".join(["x"] * 100) + "]"]
                          + [f"b{i}: &b{i} [*b{i - 1}, *b{i - 1}]" for i in range(1, 16)])
GARBAGE = bytes((i * 37 + 11) % 256 for i in range(4096))


def _text_writer(name: str, text: str | bytes) -> Callable[[Path], None]:
    def write(d: Path) -> None:
        path = d / name
        path.write_bytes(text if isinstance(text, bytes) else text.encode())
    return write


def _raw_variants(kind: str, name: str, good: bytes, extra: Callable[[Path], None], cut_before: bytes = b"",
                  huge_bytes: int = 2 << 20) -> list[Case]:
    """Damage at the byte level: truncations, empty, garbage, NUL, non-UTF-8, huge, bombs.

    YAML truncations cut before ``cut_before`` (the last required key), so that each one
    really is damaged (a YAML file cut after its last key may be a valid, shorter file)."""
    limit = good.index(cut_before) if cut_before else len(good)
    def writer(data: bytes) -> Callable[[Path], None]:
        def write(d: Path) -> None:
            (d / name).write_bytes(data)
            extra(d)
        return write

    cases = [Case(f"{kind}: truncated at {f:.0%}", kind, name, writer(good[: int(limit * f)]))
             for f in (0.1, 0.33, 0.5, 0.77, 0.95, 0.999)]
    cases += [
        Case(f"{kind}: empty file", kind, name, writer(b"")),
        Case(f"{kind}: only whitespace", kind, name, writer(b"   \n\n")),
        Case(f"{kind}: binary garbage", kind, name, writer(GARBAGE)),
        Case(f"{kind}: NUL bytes inside", kind, name, writer(good[:40] + b"\x00\x00" + good[40:])),
        Case(f"{kind}: not UTF-8", kind, name, writer(good[:30] + b"\xff\xfe\xfa" + good[30:])),
        Case(f"{kind}: huge file", kind, name, writer(good + b" " * huge_bytes), "limit"),
    ]
    if kind != "map":
        cases += [
            Case(f"{kind}: alias bomb (769-byte style)", kind, name, writer(ALIAS_BOMB.encode()), "aliases"),
            Case(f"{kind}: doubling alias bomb", kind, name, writer(DOUBLING_BOMB.encode()), "values"),
            Case(f"{kind}: nested 5000 deep", kind, name, writer(b"[" * 5000)),
            Case(f"{kind}: python object tag", kind, name,
                 writer(b"x: !!python/object/apply:os.system ['true']\n")),
            Case(f"{kind}: tab indentation", kind, name, writer(good.replace(b"\n  ", b"\n\t", 3))),
            Case(f"{kind}: a list at the top", kind, name, writer(b"- 1\n- 2\n")),
            Case(f"{kind}: a scalar at the top", kind, name, writer(b"42\n")),
        ]
    else:
        cases += [
            Case("map: nested 100000 deep", kind, name, writer(b"[" * 100_000)),
            Case("map: a 5000-digit number", kind, name,
                 writer(good.replace(b"[", b"[" + b"9" * 5000 + b", ", 1))),
            Case("map: JSON array at the top", kind, name, writer(b"[1, 2, 3]")),
        ]
    return cases


# ---- scenario cases -------------------------------------------------------------------------

def _scenario_cases() -> list[Case]:
    base = _base_scenario(BASE_MAP_FILE)

    def case(name: str, doc: dict, needle: str = "", valid: bool = False) -> Case:
        return Case(f"scenario: {name}", "scenario", "scenario.yaml", _text_writer("scenario.yaml", _yaml_text(doc)),
                    needle, valid)

    def set_(dotted: str, value: object, needle: str | None = None) -> Case:
        key = "scenario." + dotted
        return case(f"{dotted} = {value!r:.40}", _set(base, key, value), key if needle is None else needle)

    cases = [case("the base (control)", base, valid=True),
             # bow north: backing in, the ship comes from the basin north of the Olympia quay (with
             # the file's bow south, the approach point astern lies 400 m south of the quay, on land)
             case("astern berth with approach length (control)",
                  _set(_set(_set(base, "scenario.berth.approach", "astern"), "scenario.berth.approach_length_m",
                            400.0), "scenario.berth.heading_nautical_deg", 0.0),
                  valid=True),
             case("mpc and plant overrides (control)",
                  _set(_set(base, "scenario.mpc", {"weights_preset": "thesis"}), "scenario.plant",
                       {"model": {"thruster_rate_limit": True}}), valid=True)]
    bad_numbers = [True, False, "3000", None, [1.0], {"v": 1}, math.nan, math.inf, -math.inf, 1e300, -1.0]
    for value in bad_numbers:
        cases.append(set_("limits.time_s", value))
    cases.append(set_("limits.time_s", 0))
    for value in (1.5, True, -1, "7", 2**64, 1.0):
        cases.append(set_("disturbances.seed", value))
    for value in (True, "north", math.nan, math.inf, 1e9, None):
        cases.append(set_("start.heading_nautical_deg", value))
    for dotted, value in (("start.x_east_m", 1e7), ("start.y_north_m", -1e7), ("start.x_east_m", math.inf),
                          ("start.x_east_m", None), ("start.x_east_m", [1, 2]), ("berth.x_east_m", 9e5),
                          ("berth.y_north_m", -4.0e5), ("start.x_east_m", "150"), ("start.x_east_m", True)):
        cases.append(set_(dotted, value))
    cases += [
        case("start with both local and geodetic", _set(base, "scenario.start.lat_deg", 60.0), "scenario.start"),
        case("start with x only", _delete(base, "scenario.start.y_north_m"), "scenario.start"),
        case("start at lat 95", _set(_delete(_delete(base, "scenario.start.x_east_m"), "scenario.start.y_north_m"),
                                     "scenario.start.lat_deg", 95.0) | {}, "scenario.start"),
        case("berth at lon 200", _set(_set(_delete(_delete(base, "scenario.berth.x_east_m"),
                                                   "scenario.berth.y_north_m"), "scenario.berth.lat_deg", 60.15),
                                      "scenario.berth.lon_deg", 200.0), "scenario.berth.lon_deg"),
        case("start is a string", _set(base, "scenario.start", "here"), "scenario.start"),
        case("start is null", _set(base, "scenario.start", None), "scenario.start"),
        case("berth is a list", _set(base, "scenario.berth", []), "scenario.berth"),
        case("start has a yaw key", _set(base, "scenario.start.yaw_deg", 3.0), "nautical"),
    ]
    for value in ("sideways", True, 1, None):
        cases.append(set_("berth.approach", value))
    for value in (-10.0, 0.0, 1e9, "long", True, math.nan):
        cases.append(set_("berth.approach_length_m", value))
    disturbance_values = {
        "current.speed_mps": (-1.0, math.nan, math.inf, 1e30, True, "1", 11.0),
        "current.set_toward_deg": (math.nan, 1e5, True),
        "current.variation_sigma_mps": (-0.1, 1e3),
        "current.variation_time_constant_s": (0.0, -1.0, math.inf),
        "wind.speed_mps": (-1.0, 1e3, math.nan, True),
        "wind.from_deg": (math.inf,),
        "wind.air_density_kg_m3": (0.0, -1.0, 100.0),
        "bias.force_north_n": (1e30, math.nan, "x"),
        "bias.force_east_n": (-1e30,),
        "bias.moment_down_nm": (math.inf,),
        "noise.enabled": (1, "yes", None),
        "noise.position_sigma_m": (-1.0, 1e6, math.nan),
        "noise.heading_sigma_deg": (-1.0,),
        "noise.velocity_sigma_mps": (1e9,),
        "noise.yaw_rate_sigma_degps": (True,),
    }
    for dotted, values in disturbance_values.items():
        for value in values:
            cases.append(set_(f"disturbances.{dotted}", value))
    unknown = [("scenario.tide", 1.0), ("scenario.disturbances.waves", {"height_m": 2.0}),
               ("scenario.disturbances.current.speed_knots", 2.0), ("scenario.limits.fuel_t", 3.0),
               ("scenario.berth.fender_m", 2.0)]  # (berth.side is a key now)
    for dotted, value in unknown:
        cases.append(case(f"unknown key {dotted}", _set(base, dotted, value), dotted))
    cases.append(case("a second top-level key", base | {"extra": 1}, "top-level"))
    cases.append(case("scenario is a list", {"scenario": [1, 2]}, "scenario"))
    cases.append(case("scenario is null", {"scenario": None}, "scenario"))
    cases.append(case("disturbances is a string", _set(base, "scenario.disturbances", "calm"), "disturbances"))
    cases.append(case("wind is a list", _set(base, "scenario.disturbances.wind", [1, 2]), "wind"))
    for key in ("name", "map", "vessel", "start", "berth"):
        cases.append(case(f"missing {key}", _delete(base, f"scenario.{key}"), f"scenario.{key}"))
    for key, value in (("name", ""), ("name", 5), ("map", None), ("map", "atlantis.geojson"), ("vessel", 5),
                       ("vessel", "no_such_ship"), ("land_values", []), ("land_values", "land"),
                       ("land_property", 3)):
        cases.append(set_(key, value, "" if key in ("map", "vessel") and isinstance(value, str) else None))
    overrides = [
        ("guidance", {"magic": 1}, "scenario.guidance.magic"),
        ("guidance", {"safety_margin_m": -1.0}, "safety_margin_m"),
        ("guidance", {"sample_spacing_m": 1e-6}, "sample_spacing_m"),
        ("guidance", {"sample_spacing_m": 0.0}, "sample_spacing_m"),
        ("guidance", {"sample_spacing_m": True}, "sample_spacing_m"),
        ("guidance", {"frame_padding_m": 1e9}, "frame_padding_m"),  # its own ceiling
        ("guidance", {"connect_neighbours": 2.5}, "connect_neighbours"),
        ("guidance", {"safety_margin_m": math.nan}, "safety_margin_m"),
        ("guidance", "thesis", "scenario.guidance"),
        ("navigation", {"estimator.magic": True}, "scenario.navigation.estimator.magic"),
        ("navigation", {"estimator.enabled": 1.5}, "scenario.navigation.estimator.enabled"),
        ("navigation", {"estimator": {"position_sigma_m": -1.0}}, "position_sigma_m"),
        ("navigation", {"vessel": "supply_vessel"}, "scenario.navigation.vessel"),
        ("mpc", {"horizon_steps": 2.5}, "scenario.mpc.horizon_steps"),
        ("mpc", {"horizon_steps": True}, "scenario.mpc.horizon_steps"),
        ("mpc", {"weights_preset": 3}, "scenario.mpc.weights_preset"),
        ("mpc", {"weights_preset": "fast"}, "weights_preset"),
        ("mpc", {"input_rate_max_per_s": [1.0, 2.0]}, "scenario.mpc.input_rate_max_per_s"),
        ("mpc", {"input_rate_max_per_s": [math.nan, 1.0, 1.0]}, "scenario.mpc.input_rate_max_per_s"),
        ("mpc", {"sample_time_s": 5.0}, "sample_time_s"),
        ("mpc", "thesis", "scenario.mpc"),
        ("plant", {"vessel": "supply_vessel"}, "scenario.plant.vessel"),
        ("plant", {"start_pose": {"x_east_m": 1.0}}, "scenario.plant.start_pose.x_east_m"),
        ("plant", {"model.coriolis": "yes"}, "scenario.plant.model.coriolis"),
        ("plant", {"integration_dt_s": 0.0}, "integration_dt_s"),
        ("plant", {"current.speed_mps": 1e30}, "current.speed_mps"),
        ("plant", {"seed": 1.5}, "seed"),
        ("plant", {"teleport": True}, "scenario.plant.teleport"),
    ]
    for section, value, needle in overrides:
        cases.append(case(f"{section} override {value!r:.50}", _set(base, f"scenario.{section}", value), needle))
    cases.append(case("a current in both disturbances and plant",
                      _set(_set(base, "scenario.disturbances.current", {"speed_mps": 0.5}), "scenario.plant",
                           {"current.speed_mps": 0.3}), "scenario.plant.current.speed_mps"))
    text = _yaml_text(base)
    cases.append(Case("scenario: a key given twice", "scenario", "scenario.yaml",
                      _text_writer("scenario.yaml", text.replace("scenario:\n", "scenario:\n  name: twice\n", 1)),
                      "twice"))
    cases += _raw_variants("scenario", "scenario.yaml", text.encode(), lambda d: None, b"  berth:")
    return cases


# ---- map cases ----------------------------------------------------------------------------------

def _map_case(name: str, doc: object, needle: str = "", valid: bool = False, raw: bytes | None = None) -> Case:
    def write(d: Path) -> None:
        (d / "map.geojson").write_bytes(raw if raw is not None else json.dumps(doc).encode())
        (d / "scenario.yaml").write_text(_yaml_text(_base_scenario(str(d / "map.geojson"))))
    return Case(f"map: {name}", "map", "map.geojson", write, needle, valid)


def _map_cases() -> list[Case]:
    base = BASE_MAP
    island = f"features[{BIG_ISLAND}]"
    geometry = f"{island}.geometry"
    ring0 = f"{geometry}.coordinates[0]"
    zone = {"type": "Feature", "properties": {"name": "harbour limit", "max_speed_mps": 3.0},
            "geometry": {"type": "Polygon", "coordinates": [[[-3000, -3000], [3000, -3000], [3000, 3000],
                                                               [-3000, 3000], [-3000, -3000]]]}}

    def with_feature(feature: dict) -> dict:
        return _set(base, "features", [*base["features"], feature])

    cases = [_map_case("the base (control)", base, valid=True),
             _map_case("with a speed zone (control)", with_feature(zone), valid=True)]
    edits = [
        ("island coordinates null", geometry + ".coordinates", None),
        ("island coordinates empty", geometry + ".coordinates", []),
        ("a ring is null", ring0, None),
        ("a position is null", ring0 + "[1]", None),
        ("a coordinate is null", ring0 + "[1][0]", None),
        ("a coordinate is a string", ring0 + "[1][0]", "12.5"),
        ("a coordinate is true", ring0 + "[1][1]", True),
        ("a position of one number", ring0 + "[1]", [1.0]),
        ("a position of four numbers", ring0 + "[1]", [1.0, 2.0, 3.0, 4.0]),
        ("a coordinate of 1e12", ring0 + "[1][0]", 1e12),
        ("a ring of three positions", ring0, [[0, 0], [10, 0], [0, 0]]),
        ("an unclosed ring", ring0, [[0, 0], [100, 0], [100, 100], [0, 100]]),
        ("a self-intersecting ring", ring0, [[0, 0], [100, 100], [100, 0], [0, 100], [0, 0]]),
        ("geometry type Circle", geometry + ".type", "Circle"),
        ("geometry null", geometry, None),
        ("geometry a string", geometry, "polygon"),
        ("feature type Foo", f"{island}.type", "Foo"),
        ("properties a string", f"{island}.properties", "land"),
        ("no features", "features", []),
        ("features a mapping", "features", {"a": 1}),
        ("type Feature", "type", "Feature"),
        ("frame ecef", "ship_gnc.frame", "ecef"),
        ("origin missing", "ship_gnc.origin", None),
        ("origin lat 999", "ship_gnc.origin.lat_deg", 999.0),
        ("origin lon -999", "ship_gnc.origin.lon_deg", -999.0),
        ("origin lat a string", "ship_gnc.origin.lat_deg", "60.1"),
        ("origin lat true", "ship_gnc.origin.lat_deg", True),
        ("origin lat 1e400", "ship_gnc.origin.lat_deg", 1e400),
        ("unknown ship_gnc key", "ship_gnc.scale", 2.0),
        ("ship_gnc a list", "ship_gnc", [1]),
    ]
    for name, dotted, value in edits:
        cases.append(_map_case(name, _set(base, dotted, value)))
    cases.append(_map_case("features missing", _delete(base, "features")))
    cases.append(_map_case("ship_gnc missing", _delete(base, "ship_gnc")))
    cases.append(_map_case("geometry missing", _delete(base, geometry)))
    cases.append(_map_case("a hole outside its shell", _set(base, geometry + ".coordinates", [
        [[0, 0], [100, 0], [100, 100], [0, 100], [0, 0]], [[500, 500], [600, 500], [600, 600], [500, 500]]])))
    cases.append(_map_case("wgs84 frame with metre coordinates", _set(base, "ship_gnc.frame", "wgs84")))
    for value in ("5", True, -1.0, 0.0, 1e3, None):
        cases.append(_map_case(f"speed zone max_speed_mps {value!r}",
                               with_feature(_set(zone, "properties.max_speed_mps", value)), "max_speed_mps"))
    cases.append(_map_case("speed zone on a LineString", with_feature(_set(zone, "geometry", {
        "type": "LineString", "coordinates": [[0, 0], [10, 10]]})), "max_speed_mps"))
    cases.append(_map_case("self-intersecting speed zone", with_feature(_set(zone, "geometry.coordinates", [
        [[0, 0], [100, 100], [100, 0], [0, 100], [0, 0]]]))))
    quay = {"type": "Feature", "properties": {"kind": "quay", "name": "stub"},
            "geometry": {"type": "LineString", "coordinates": [[5, 5], [5, 5]]}}
    cases.append(_map_case("a quay of one point twice", with_feature(quay), "stub"))
    cases.append(_map_case("a quay of one position", with_feature(_set(quay, "geometry.coordinates", [[5, 5]]))))
    cases.append(_map_case("a MultiPolygon of nothing", with_feature(
        {"type": "Feature", "properties": {"kind": "land"}, "geometry": {"type": "MultiPolygon", "coordinates": []}})))
    text = json.dumps(base)
    cases.append(_map_case("NaN coordinate", None, raw=text.replace("[", "[NaN, ", 8).encode()))
    number = json.dumps(base["features"][BIG_ISLAND]["geometry"]["coordinates"][0][1][0])
    cases.append(_map_case("Infinity coordinate", None, raw=text.replace(number, "Infinity", 1).encode()))
    cases.append(_map_case("a 1e400 coordinate", None, raw=text.replace(number, "1e400", 1).encode()))
    many = with_feature({"type": "Feature", "properties": {"kind": "obstacle"}, "geometry": {
        "type": "MultiPoint", "coordinates": [[float(i % 1000), float(i // 1000)] for i in range(210_000)]}})
    cases.append(_map_case("210 000 positions", many, "positions"))
    def scenario_for_map(d: Path) -> None:
        (d / "scenario.yaml").write_text(_yaml_text(_base_scenario(str(d / "map.geojson"))))

    cases += _raw_variants("map", "map.geojson", json.dumps(base, indent=1).encode(), scenario_for_map,
                           huge_bytes=33 << 20)
    return cases


# ---- vessel cases -------------------------------------------------------------------------------

def _vessel_cases() -> list[Case]:
    base = yaml.safe_load(FERRY_TEXT)

    def case(name: str, text: str | bytes, needle: str = "", valid: bool = False) -> Case:
        def write(d: Path) -> None:
            (d / "vessel.yaml").write_bytes(text if isinstance(text, bytes) else text.encode())
            (d / "scenario.yaml").write_text(_yaml_text(_base_scenario(BASE_MAP_FILE, str(d / "vessel.yaml"))))
        return Case(f"vessel: {name}", "vessel", "vessel.yaml", write, needle, valid)

    def set_(dotted: str, value: object, needle: str | None = None) -> Case:
        key = "vessel." + dotted
        return case(f"{dotted} = {value!r:.40}", _yaml_text(_set(base, key, value)), key if needle is None else needle)

    cases = [case("the ferry (control)", FERRY_TEXT, valid=True),
             case("without astern_max_force_n (control)",
                  _yaml_text(_delete(base, "vessel.thrusters.astern_max_force_n")), valid=True)]
    for value in (True, "180", math.nan, math.inf, 1e300, -180.0, 0.0, 1e6):
        cases.append(set_("length.value", value, "vessel.length"))
    for dotted, value, needle in (
            ("length.unit", "kg", "vessel.length"), ("length.unit", "furlong", "vessel.length"),
            ("length", 180.0, "vessel.length"), ("length.unit", None, "vessel.length"),
            ("mass.value", 1e300, "vessel.mass"), ("mass.value", True, "vessel.mass"),
            ("beam.value", 500.0, "vessel.beam"), ("draft.value", -1.0, "vessel.draft"),
            ("gravity.value", 0.0, "vessel.gravity"), ("gravity.value", 98.0, "vessel.gravity"),
            ("rigid_body.x_g.value", 1000.0, "vessel.rigid_body.x_g"),
            ("rigid_body.radius_of_gyration_z.value", 0.0, "vessel.rigid_body.radius_of_gyration_z"),
            ("damping_matrix_bis[0][0]", 1e300, "vessel.damping_matrix_bis[0][0]"),
            ("damping_matrix_bis[1][1]", math.nan, "vessel.damping_matrix_bis[1][1]"),
            ("damping_matrix_bis[1][1]", None, "vessel.damping_matrix_bis[1][1]"),
            ("damping_matrix_bis[1][1]", True, "vessel.damping_matrix_bis[1][1]"),
            ("damping_matrix_bis[1]", [1.0, 2.0], "vessel.damping_matrix_bis[1]"),
            ("mass_matrix_bis", [[1.0, 0.0, 0.0]], "vessel.mass_matrix_bis"),
            ("mass_matrix_bis[0][0]", -1.1274, "vessel.mass_matrix_bis"),
            ("mass_matrix_si", [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]], "mass_matrix"),
            ("quadratic_damping.surge.value", 1e300, "vessel.quadratic_damping.surge"),
            ("quadratic_damping.yaw.value", -1.0, "vessel.quadratic_damping.yaw"),
            ("thrusters.time_constants.value", [8.0, 0.0, 8.0], "vessel.thrusters.time_constants"),
            ("thrusters.time_constants.value", [8.0, 1e9, 8.0], "vessel.thrusters.time_constants"),
            ("thrusters.time_constants.value", [8.0, 8.0], "vessel.thrusters.time_constants"),
            ("thrusters.max.value", [1e30, 1.0, 400.0], "vessel.thrusters.max"),
            ("thrusters.min.value", [4.0, -1.0, -400.0], "vessel.thrusters.min"),
            ("thrusters.max.value", [-1.0, 1.0, 400.0], "vessel.thrusters.max"),
            ("thrusters.min.value", [-4.0, 0.5, -400.0], "vessel.thrusters.min"),
            ("thrusters.max_rate.value", [0.0, 50.0, 20.0], "vessel.thrusters.max_rate"),
            ("thrusters.astern_max_force_n", True, "vessel.thrusters.astern_max_force_n"),
            ("thrusters.astern_max_force_n", -1.0, "vessel.thrusters.astern_max_force_n"),
            ("thrusters.astern_max_force_n", 1.0e7, "vessel.thrusters.astern_max_force_n"),
            ("thrusters.astern_max_force_n", "2.6 MN", "vessel.thrusters.astern_max_force_n"),
            ("thrusters.astern_max_force_n", math.nan, "vessel.thrusters.astern_max_force_n"),
            ("windage.frontal_area.value", -1.0, "vessel.windage.frontal_area"),
            ("windage.lateral_area.value", 1e9, "vessel.windage.lateral_area"),
            ("windage.cx.value", math.nan, "vessel.windage.cx"),
            ("name", 5, "vessel.name"), ("source", "", "vessel.source"),
            ("thrusters.boost", 1.0, "vessel.thrusters.boost"), ("hull_speed", 1.0, "vessel.hull_speed")):
        cases.append(set_(dotted, value, needle))
    cases.append(case("missing thrusters", _yaml_text(_delete(base, "vessel.thrusters")), "vessel.thrusters"))
    cases.append(case("missing mass", _yaml_text(_delete(base, "vessel.mass")), "vessel.mass"))
    cases.append(case("no mass matrix", _yaml_text(_delete(base, "vessel.mass_matrix_bis")), "mass_matrix"))
    cases.append(case("vessel is a list", _yaml_text({"vessel": [1]}), "vessel"))
    cases += _raw_variants("vessel", "vessel.yaml", FERRY_TEXT.encode(),
                           lambda d: (d / "scenario.yaml").write_text(
                               _yaml_text(_base_scenario(BASE_MAP_FILE, str(d / "vessel.yaml")))), b"  windage:")
    return cases


# ---- study cases --------------------------------------------------------------------------------

def _study_cases() -> list[Case]:
    base = {"study": {"name": "corpus", "scenario": str(CONFIG / "scenarios" / "dogleg_channel.yaml"),
                      "cases": [{"name": "calm", "disturbances": {}},
                                {"name": "breeze", "disturbances": {"wind": {"speed_mps": 5.0}}}]}}

    def case(name: str, doc: object, needle: str = "", valid: bool = False) -> Case:
        return Case(f"study: {name}", "study", "study.yaml", _text_writer("study.yaml", _yaml_text(doc)), needle, valid)

    cases = [case("the base (control)", base, valid=True)]
    for dotted, value, needle in (
            ("study.cases", [], "study.cases"), ("study.cases", "all", "study.cases"),
            ("study.cases[0]", "calm", "study.cases[0]"), ("study.cases[0].name", 5, "study.cases[0].name"),
            ("study.cases[0].name", "", "study.cases[0].name"), ("study.cases[0].weather", {}, "weather"),
            ("study.cases[1].disturbances", {"wind": {"speed_mps": 1e30}}, "speed_mps"),
            ("study.cases[1].disturbances", {"wind": {"speed_knots": 40.0}}, "speed_knots"),
            ("study.cases[1].disturbances", "calm", "study.cases[1].disturbances"),
            ("study.cases[1].disturbances", {"seed": 1.5}, "seed"),
            ("study.cases[1].limits", {"time_s": True}, "time_s"),
            ("study.cases[1].guidance", {"sample_spacing_m": 1e-6}, "sample_spacing_m"),
            ("study.cases[1].mpc", {"horizon_steps": 2.5}, "horizon_steps"),
            ("study.cases[1].name", "calm", "named like"),
            ("study.scenario", str(CONFIG / "scenarios" / "atlantis.yaml"), "does not exist"),
            ("study.scenario", 7, "study.scenario"), ("study.budget", 1, "study.budget")):
        cases.append(case(f"{dotted} = {value!r:.40}", _set(base, dotted, value), needle))
    cases.append(case("missing cases", _delete(base, "study.cases"), "study.cases"))
    cases.append(case("missing scenario", _delete(base, "study.scenario"), "study.scenario"))
    cases.append(Case("study: cases sharing disturbances by an alias (control)", "study", "study.yaml",
                      _text_writer("study.yaml", f"study:\n  scenario: {base['study']['scenario']}\n  cases:\n"
                                   "    - {name: calm, disturbances: &calm {wind: {speed_mps: 1.0}}}\n"
                                   "    - {name: calm again, disturbances: *calm}\n"), valid=True))
    text = _yaml_text(base)
    cases += _raw_variants("study", "study.yaml", text.encode(), lambda d: None, b"  cases:")
    return cases


# ---- seeded random edits: any outcome but a traceback, a hang or a bad error ------------------

HOSTILE = [None, True, False, 0, -1, 1.5, 1e308, -1e308, math.nan, math.inf, -math.inf, "", "x", [], {},
           [1, 2, 3], {"a": 1}, 2**70, 5e-324, -0.0, "1e3", [[0, 0]], [None, None]]


def _paths(node: object, prefix: str = "") -> list[str]:
    """Dotted paths of every value in a document (containers and leaves)."""
    out = []
    if isinstance(node, dict):
        for key, value in node.items():
            path = f"{prefix}.{key}" if prefix else str(key)
            out += [path, *_paths(value, path)]
    elif isinstance(node, list):
        for index, value in enumerate(node):
            path = f"{prefix}[{index}]"
            out += [path, *_paths(value, path)]
    return out


def _random_cases(seed: int = 11, per_kind: int = 20) -> list[Case]:
    import random

    rng = random.Random(seed)
    scenario = _base_scenario(BASE_MAP_FILE)
    vessel = yaml.safe_load(FERRY_TEXT)
    cases = []
    for kind, doc in (("scenario", scenario), ("vessel", vessel), ("map", BASE_MAP)):
        paths = _paths(doc)
        for _ in range(per_kind):
            edits = [(rng.choice(paths), rng.choice(HOSTILE)) for _ in range(rng.randint(1, 3))]
            mutated = doc
            for path, value in edits:
                try:
                    mutated = _set(mutated, path, value)
                except (KeyError, IndexError, TypeError):
                    continue  # an earlier edit replaced a parent: this one does not apply
            label = "; ".join(f"{p} = {v!r:.20}" for p, v in edits)
            if kind == "map":
                case = _map_case(f"random: {label}", mutated)
            elif kind == "vessel":
                text = _yaml_text(mutated)

                def write(d: Path, text: str = text) -> None:
                    (d / "vessel.yaml").write_text(text)
                    (d / "scenario.yaml").write_text(_yaml_text(_base_scenario(BASE_MAP_FILE, str(d / "vessel.yaml"))))
                case = Case(f"vessel: random: {label}", "vessel", "vessel.yaml", write)
            else:
                case = Case(f"scenario: random: {label}", "scenario", "scenario.yaml",
                            _text_writer("scenario.yaml", _yaml_text(mutated)))
            case.valid = None
            cases.append(case)
    return cases


def build_corpus() -> list[Case]:
    """Every case, in a fixed order (deterministic: the corpus is generated, random edits seeded)."""
    return _scenario_cases() + _map_cases() + _vessel_cases() + _study_cases() + _random_cases()


# ---- running ---------------------------------------------------------------------------------

def check_in_process(kind: str, directory: Path) -> None:
    """What ``ship-gnc run`` (or ``docking_study``) checks before any node starts."""
    if kind == "study":
        from ship_gnc_sim.study import prepare_cases

        prepare_cases(directory / "study.yaml", directory / "out")
    else:
        from ship_gnc_run.stack import check_run_inputs

        check_run_inputs(directory / "scenario.yaml")


def _child() -> None:
    """Worker: reads ``kind<TAB>directory`` lines, answers one JSON line per case."""
    import resource
    import traceback

    import ship_gnc_run.stack  # noqa: F401 - the heavy imports before the limit
    import ship_gnc_sim.study  # noqa: F401
    import ship_mpc.settings  # noqa: F401
    import ship_navigation.settings  # noqa: F401
    import ship_plant.settings  # noqa: F401
    from ship_gnc_common.errors import ConfigError

    with open("/proc/self/statm") as statm:
        mapped = int(statm.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    limit = mapped + MEMORY_LIMIT_BYTES
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
    for line in sys.stdin:
        kind, directory = line.rstrip("\n").split("\t")
        started = time.perf_counter()
        try:
            check_in_process(kind, Path(directory))
            answer = {"outcome": "accepted", "message": ""}
        except ConfigError as exc:
            answer = {"outcome": "refused", "message": f"ship-gnc run: {exc}"}
        except BaseException as exc:  # noqa: BLE001 - anything else is the traceback we count
            answer = {"outcome": "traceback", "message": "".join(traceback.format_exception(exc))[-2000:]}
        answer["seconds"] = time.perf_counter() - started
        print(json.dumps(answer), flush=True)


def run_corpus(cases: list[Case], root: Path, timeout_s: float = CASE_TIMEOUT_S) -> list[Result]:
    """Write and check every case; a case without an answer in ``timeout_s`` is a hang."""
    for index, case in enumerate(cases):
        directory = root / f"case{index:03d}"
        directory.mkdir(parents=True, exist_ok=True)
        case.write(directory)
    results: list[Result] = []
    index = 0
    while index < len(cases):
        proc = subprocess.Popen([sys.executable, __file__, "--child"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                                stderr=subprocess.DEVNULL, text=True, env={**os.environ, "PYTHONWARNINGS": "ignore"})
        selector = selectors.DefaultSelector()
        selector.register(proc.stdout, selectors.EVENT_READ)
        try:
            while index < len(cases):
                case = cases[index]
                proc.stdin.write(f"{case.kind}\t{root / f'case{index:03d}'}\n")
                proc.stdin.flush()
                started = time.monotonic()
                if not selector.select(timeout_s):
                    results.append(Result(case, "hang", f"no answer in {timeout_s} s", time.monotonic() - started))
                    index += 1
                    break  # a fresh worker for the rest
                line = proc.stdout.readline()
                if not line:  # the worker died (e.g. killed by the memory limit)
                    results.append(Result(case, "traceback", "the checking process died",
                                          time.monotonic() - started))
                    index += 1
                    break
                answer = json.loads(line)
                results.append(Result(case, answer["outcome"], answer["message"], answer["seconds"]))
                index += 1
        finally:
            selector.close()
            proc.kill()
            proc.wait()
    return results


def format_counts(label: str, counts: Counts) -> str:
    return (f"{label}: {counts.cases} cases ({', '.join(f'{k} {v}' for k, v in counts.by_kind.items())}; "
            f"{counts.random_edits} of them seeded random edits): "
            f"{counts.tracebacks} tracebacks, {counts.hangs} hangs, {counts.accepted_wrongly} accepted wrongly, "
            f"{counts.refused_wrongly} refused wrongly, {counts.multi_line} multi-line errors, "
            f"{counts.unnamed} errors not naming file/key; slowest {counts.slowest_s:.2f} s")


if __name__ == "__main__" and sys.argv[1:] == ["--child"]:
    _child()
