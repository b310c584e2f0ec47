"""Harbour maps from GeoJSON: land polygons and quays in the local ``map`` frame (ENU, m).

A map is a GeoJSON FeatureCollection with a ``ship_gnc`` member that declares its frame::

    "ship_gnc": {"frame": "local", "origin": {"lat_deg": 60.16, "lon_deg": 24.95}}
    "ship_gnc": {"frame": "wgs84", "origin": {"lat_deg": 60.16, "lon_deg": 24.95}}

``local`` coordinates are metres east and north of the origin; ``wgs84`` ones are
``[lon, lat]`` degrees, projected here to the local tangent plane at the origin (WGS84
radii of curvature; good to about 1e-4 of the distance over a harbour's few km).

A file without a ``ship_gnc`` member is plain RFC 7946: WGS84 by definition, its origin the
middle of its positions' lon/lat bounds.

Every feature is land, a quay, a speed zone or explicitly ignored, by the rules of
:mod:`ship_guidance.map_features` (the project's ``kind``, the scenario's ``land_property``,
ignore rules, ``max_speed_mps``, OpenStreetMap tags); one that no rule classifies is an error
naming it, and :meth:`HarbourMap.summary` counts each class and lists what was ignored.

The document is validated by :mod:`ship_guidance.file_schemas` first (strict types, every
coordinate a finite number in range, rings closed with 4 or more positions, no empty
geometry, size limits); then every bad feature is refused by index and name:
self-intersecting rings, unknown geometry, an empty map.  NaN and Infinity (which
Python's json would read) are refused.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import shapely
from shapely.geometry import LineString, MultiPolygon, Polygon, shape
from shapely.validation import explain_validity

from ship_gnc_common.errors import ConfigError
from ship_gnc_common.safe_yaml import read_text_bounded
from ship_gnc_common.schemas import StrictModel, validate
from ship_guidance.file_schemas import (
    GEOMETRIES,
    MAX_COORDINATE_M,
    MAX_MAP_BYTES,
    MAX_MAP_VERTICES,
    Feature,
    FeatureCollection,
    SpeedLimit,
)
from ship_guidance.file_schemas import PlainFeatureCollection as _PlainCollection
from ship_guidance.map_features import (
    IGNORED,
    LAND,
    QUAY,
    SPEED_ZONE,
    FeatureError,
    Rules,
    check_ignore_rules,
    classify,
    line_width_m,
)

SUPPORTED = {"Polygon", "MultiPolygon", "LineString", "MultiLineString", "Point", "MultiPoint"}
MAP_GRID_M = 1e-3  # map coordinates are snapped to this grid (metres) when a map is loaded
OUTLINE_QUAD_SEGS = 2  # segments per quarter circle of conservative_outline's buffer
WGS84_A = 6378137.0  # semi-major axis (m)
WGS84_E2 = 6.69437999014e-3  # first eccentricity squared


@dataclass(frozen=True)
class Origin:
    """Geodetic origin of the local frame."""

    lat_deg: float
    lon_deg: float


@dataclass
class HarbourMap:
    """Land (one geometry), quays and the extent, all in local ENU metres."""

    land: shapely.Geometry
    quays: list[LineString]
    origin: Origin
    source: str
    names: list[str] = field(default_factory=list)
    # (zone, its max_speed_mps): the map's speed limits, in the order of the features
    speed_zones: tuple[tuple[Polygon, float], ...] = ()
    counts: dict[str, int] = field(default_factory=dict)  # features per class (map_features)
    ignored: tuple[str, ...] = ()  # each ignored feature and the rule that ignored it
    # the exact text the map was built from and the digest of text and classification rules:
    # every consumer (planner, guidance, the run's judge, the report) builds its map from one
    # text through this loader, and the digest says it is the same map (docs/safety.md)
    text: str = ""
    digest: str = ""

    def summary(self) -> str:
        """One line: how many features are land, quay, speed zone and ignored (and which)."""
        total = sum(self.counts.values())
        shown = "; ".join(self.ignored[:5]) + ("; ..." if len(self.ignored) > 5 else "")
        return (f"map {self.source}: {total} features: " + ", ".join(f"{n} {k}" for k, n in self.counts.items())
                + (f" (ignored: {shown})" if self.ignored else ""))

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """(min_x, min_y, max_x, max_y) of the land and quays."""
        geoms = [self.land, *self.quays]
        return shapely.total_bounds(geoms)

    def clearance(self, geom: shapely.Geometry) -> float:
        """Distance (m) from ``geom`` to the nearest land or quay; 0 when touching."""
        obstacles = [self.land, *self.quays]
        return float(min(geom.distance(o) for o in obstacles if not o.is_empty))

    def is_on_land(self, x: float, y: float) -> bool:
        """True when the point lies on land."""
        return bool(self.land.covers(shapely.Point(x, y)))

    def for_planning(self, tolerance_m: float, above_vertices: int) -> HarbourMap:
        """The map the route planner plans on: this one, or, when its land has more than
        ``above_vertices`` vertices, the same map with the land replaced by
        :func:`conservative_outline` (``tolerance_m``): a few hundred vertices instead of
        150,000, and a superset of the land, so every clearance the planner measures is at most
        the true one.  The run's judge, the report and guidance's per-step checks keep the map
        as loaded (the one map object); only the planner's search runs on the outline."""
        if tolerance_m <= 0.0 or int(shapely.get_num_coordinates(self.land)) <= above_vertices:
            return self
        outline = conservative_outline(self.land, tolerance_m)
        return self if outline is None else replace(self, land=outline)


def project_wgs84(lon_deg: float, lat_deg: float, origin: Origin) -> tuple[float, float]:
    """WGS84 lon/lat to metres east/north on the tangent plane at ``origin``."""
    lat0 = math.radians(origin.lat_deg)
    s = math.sin(lat0)
    denom = 1.0 - WGS84_E2 * s * s
    prime_vertical = WGS84_A / math.sqrt(denom)
    meridional = WGS84_A * (1.0 - WGS84_E2) / denom**1.5
    return (math.radians(lon_deg - origin.lon_deg) * prime_vertical * math.cos(lat0),
            math.radians(lat_deg - origin.lat_deg) * meridional)


def load_map(path: str | Path, land_property: str = "kind",
             land_values: tuple[str, ...] = ("land", "obstacle"), ignore: tuple[str, ...] = ()) -> HarbourMap:
    """Load and validate a GeoJSON harbour map (JSON only: nothing is evaluated); every
    feature classified by :mod:`ship_guidance.map_features` (``ignore``: the scenario's
    ignore rules, added to the map's own)."""
    path = Path(path)
    source = str(path)
    text = read_text_bounded(path, MAX_MAP_BYTES, "map file")
    try:
        doc = json.loads(text, parse_constant=_refuse_constant)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(source, "", f"not valid GeoJSON (JSON error: {exc})") from None
    except RecursionError:
        raise ConfigError(source, "", "not valid GeoJSON: nested too deeply") from None
    except ValueError as exc:  # NaN/Infinity (below), an integer of thousands of digits
        raise ConfigError(source, "", f"not valid GeoJSON: {exc}") from None
    return _map_from_json(doc, source, Rules(land_property, tuple(land_values), tuple(ignore)), text)


def map_from_text(text: str, source: str, land_property: str = "kind",
                  land_values: tuple[str, ...] = ("land", "obstacle"), ignore: tuple[str, ...] = ()) -> HarbourMap:
    """A map from its GeoJSON text (e.g. the map a bag carries in ``guidance/run_files``),
    checked exactly as :func:`load_map` checks a file."""
    if len(text.encode("utf-8", errors="surrogatepass")) > MAX_MAP_BYTES:
        raise ConfigError(source, "", f"map is more than the limit of {MAX_MAP_BYTES} bytes")
    try:
        doc = json.loads(text, parse_constant=_refuse_constant)
    except json.JSONDecodeError as exc:
        raise ConfigError(source, "", f"not valid GeoJSON (JSON error: {exc})") from None
    except RecursionError:
        raise ConfigError(source, "", "not valid GeoJSON: nested too deeply") from None
    except ValueError as exc:
        raise ConfigError(source, "", f"not valid GeoJSON: {exc}") from None
    return _map_from_json(doc, source, Rules(land_property, tuple(land_values), tuple(ignore)), text)


def map_digest(text: str, rules: Rules) -> str:
    """sha256 of a map's text and the rules that classified it (the same text under another
    land rule is another map)."""
    h = hashlib.sha256(text.encode("utf-8", errors="surrogatepass"))
    h.update(json.dumps([rules.land_property, list(rules.land_values), list(rules.ignore)]).encode())
    return h.hexdigest()


def _refuse_constant(name: str) -> float:
    raise ValueError(f"{name} is not a JSON number (coordinates must be finite)")


def _count_positions(coordinates: object) -> int:
    """Positions in a nested coordinate list (iterative: no recursion on hostile nesting)."""
    count, stack = 0, [coordinates]
    while stack:
        item = stack.pop()
        if isinstance(item, list):
            if item and not isinstance(item[0], list):
                count += 1
            else:
                stack.extend(item)
    return count


def map_from_geojson(doc: object, source: str, land_property: str = "kind",
                     land_values: tuple[str, ...] = ("land", "obstacle"), ignore: tuple[str, ...] = ()) -> HarbourMap:
    """Build a :class:`HarbourMap` from a GeoJSON document built in memory (e.g. shapely's
    ``mapping()``, whose coordinates are tuples): normalised to what JSON holds, then as
    :func:`load_map` (NaN and infinities refused the same way)."""
    try:
        text = json.dumps(doc)
        doc = json.loads(text, parse_constant=_refuse_constant)
    except (TypeError, ValueError) as exc:
        raise ConfigError(source, "", f"not a GeoJSON document: {exc}") from None
    except RecursionError:
        raise ConfigError(source, "", "not valid GeoJSON: nested too deeply") from None
    return _map_from_json(doc, source, Rules(land_property, tuple(land_values), tuple(ignore)), text)


def _meta(doc: dict, source: str) -> tuple[str, Origin, tuple[str, ...]]:
    """(frame, origin, ignore rules) from the ``ship_gnc`` member; a file without one is plain
    RFC 7946: WGS84 by definition, its origin the middle of its positions' lon/lat bounds."""
    if "ship_gnc" not in doc:
        validate(_PlainCollection, doc, source)
        return "wgs84", _derived_origin(doc, source), ()
    if not isinstance(doc["ship_gnc"], dict) or doc["ship_gnc"].get("frame") not in ("local", "wgs84"):
        raise ConfigError(source, "ship_gnc.frame", "declare the frame: \"local\" (metres) or \"wgs84\"")
    meta = validate(FeatureCollection, doc, source).ship_gnc
    try:
        ignore = check_ignore_rules(meta.ignore or ())
    except ValueError as exc:
        raise ConfigError(source, "ship_gnc.ignore", str(exc)) from None
    return meta.frame, Origin(meta.origin.lat_deg, meta.origin.lon_deg), ignore


def _derived_origin(doc: dict, source: str) -> Origin:
    lons, lats = [], []
    for feature in doc.get("features") or []:
        geometry = feature.get("geometry") if isinstance(feature, dict) else None
        coordinates = geometry.get("coordinates") if isinstance(geometry, dict) else None
        stack = [coordinates]
        while stack:
            item = stack.pop()
            if isinstance(item, list) and item and not isinstance(item[0], list):
                if len(item) >= 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in item[:2]):
                    lons.append(float(item[0]))
                    lats.append(float(item[1]))
            elif isinstance(item, list):
                stack.extend(item)
    if not lons:
        raise ConfigError(source, "features", "the map is empty: no positions to derive its origin from")
    lon, lat = (min(lons) + max(lons)) / 2.0, (min(lats) + max(lats)) / 2.0
    if not (-180.0 <= lon <= 180.0 and -90.0 <= lat <= 90.0):
        raise ConfigError(source, "features", "a file without a ship_gnc member is RFC 7946 (WGS84 lon/lat "
                                              f"degrees), but its positions centre on [{lon:.6g}, {lat:.6g}]")
    return Origin(lat, lon)


def _map_from_json(doc: object, source: str, rules: Rules, text: str) -> HarbourMap:
    """Build a :class:`HarbourMap` from a document as ``json`` parses it (lists, not tuples)
    out of ``text``."""
    scenario_rules = rules
    if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection":
        raise ConfigError(source, "type", "a map must be a GeoJSON FeatureCollection")
    frame, origin, map_ignore = _meta(doc, source)
    rules = Rules(rules.land_property, rules.land_values, (*map_ignore, *rules.ignore))
    features = doc.get("features")
    if not features:
        raise ConfigError(source, "features", "the map is empty: no features")
    wgs84 = frame == "wgs84"
    land_parts, quays, names, zones = [], [], [], []
    counts = {LAND: 0, QUAY: 0, SPEED_ZONE: 0, IGNORED: 0}
    ignored: list[str] = []
    vertices = 0
    for index, raw_feature in enumerate(features):
        where = f"features[{index}]"
        if not isinstance(raw_feature, dict) or not isinstance(raw_feature.get("geometry"), dict):
            raise ConfigError(source, where, "not a GeoJSON Feature with a geometry")
        props = raw_feature.get("properties") or {}
        if not isinstance(props, dict):
            raise ConfigError(source, f"{where}.properties", "properties must be a mapping (or null)")
        name = str(props.get("name", f"#{index}"))
        fid = raw_feature.get("id")
        label = f"id {str(fid)[:40]}, '{name[:80]}'" if isinstance(fid, (str, int)) else f"'{name[:80]}'"
        where = f"{where} ({label})"
        validate(Feature, raw_feature, source, where)
        geometry = raw_feature["geometry"]
        gtype = geometry.get("type")
        if not isinstance(gtype, str) or gtype not in SUPPORTED:  # a list or mapping is no type name
            raise ConfigError(source, where,
                              f"unsupported geometry type {gtype!r:.40} (supported: {sorted(SUPPORTED)})")
        validate(GEOMETRIES[gtype], geometry, source, f"{where}.geometry")
        vertices += _count_positions(geometry["coordinates"])
        if vertices > MAX_MAP_VERTICES:
            raise ConfigError(source, where, f"the map has more than {MAX_MAP_VERTICES} positions (the limit)")
        try:
            cls, why = classify(props, gtype, rules)
            width = line_width_m(props) if cls == LAND and gtype in ("LineString", "MultiLineString") else None
        except FeatureError as exc:
            raise ConfigError(source, f"{where}.{exc.key}", exc.problem) from None
        counts[cls] += 1
        if cls == IGNORED:
            ignored.append(f"{where}: {why}")
            continue
        if wgs84:
            _check_degrees(geometry["coordinates"], source, where)
            geometry = _projected(geometry, origin, source, where)
        try:
            geom = shape(geometry)
        except (ValueError, TypeError, AttributeError, shapely.errors.GeometryTypeError) as exc:
            raise ConfigError(source, where, f"invalid geometry: {exc}") from None
        polygonal = gtype in ("Polygon", "MultiPolygon")
        if cls == SPEED_ZONE:
            if "max_speed_mps" not in props:
                raise ConfigError(source, f"{where}.properties.max_speed_mps",
                                  "a speed zone needs its max_speed_mps (m/s)")
            limit = validate(_SpeedZoneProps, {"max_speed_mps": props["max_speed_mps"]}, source,
                             f"{where}.properties").max_speed_mps
            if not polygonal:
                raise ConfigError(source, f"{where}.properties.max_speed_mps",
                                  f"a speed zone must be a Polygon or MultiPolygon, not a {gtype}")
            if not geom.is_valid:
                raise ConfigError(source, where, f"invalid speed zone polygon: {explain_validity(geom)}")
            zones.extend((shapely.set_precision(p, MAP_GRID_M), limit) for p in as_polygons(geom))
        elif cls == QUAY:
            if gtype not in ("LineString", "MultiLineString"):
                raise ConfigError(source, f"{where}.geometry.type",
                                  f"a quay ({why}) is a LineString or a MultiLineString, not a {gtype}")
            for part in _lines(geom):
                if part.length <= 0.0:
                    raise ConfigError(source, where, "a quay needs two distinct points")
                quays.append(part)
        else:
            land_parts.append(_land_area(geom, gtype, width, source, where, why))
            names.append(name)
        # (land) every feature is now one of the four classes: none is dropped unnamed
    if not land_parts and not quays:
        raise ConfigError(source, "features", "no land: mark polygons kind: land (or use OpenStreetMap land "
                                              f"tags, or the scenario's {rules.land_property}: "
                                              f"{list(rules.land_values)[:10]})")
    # on a 1 mm grid: vertices closer than that (e.g. 5e-324 apart, found by the property
    # tests) make GEOS's distance and union divide by zero; a millimetre is far below any
    # map's accuracy
    land = shapely.union_all(land_parts, grid_size=MAP_GRID_M) if land_parts else MultiPolygon()
    quays = [shapely.set_precision(q, MAP_GRID_M) for q in quays]
    return HarbourMap(land=land, quays=quays, origin=origin, source=source, names=names,
                      speed_zones=tuple(zones), counts=counts, ignored=tuple(ignored), text=text,
                      digest=map_digest(text, scenario_rules))


def _lines(geom: shapely.Geometry) -> list[LineString]:
    return [geom] if isinstance(geom, LineString) else [g for g in geom.geoms if isinstance(g, LineString)]


def _land_area(geom: shapely.Geometry, gtype: str, width: float | None, source: str, where: str,
               why: str) -> shapely.Geometry:
    """The area a land feature covers: a polygon as it is, a closed line as the ring it draws,
    an open line as a strip ``width`` m wide; a point is refused (it has no size)."""
    if gtype in ("Point", "MultiPoint"):
        raise ConfigError(source, f"{where}.geometry.type",
                          f"a land feature ({why}) that is a {gtype} has no size to avoid: give it an area or a "
                          "line, or declare an ignore rule for it")
    if gtype in ("LineString", "MultiLineString"):
        parts = []
        for line in _lines(geom):
            if line.is_closed and len(line.coords) >= 4:
                ring = Polygon(line.coords)
                if not ring.is_valid:
                    raise ConfigError(source, where, f"invalid closed line (as an area): {explain_validity(ring)}")
                parts.append(ring)
            else:
                parts.append(line.buffer(width / 2.0, cap_style="flat"))
        geom = shapely.union_all(parts, grid_size=MAP_GRID_M)
    if not geom.is_valid:
        raise ConfigError(source, where, f"invalid polygon: {explain_validity(geom)}")
    if geom.is_empty or geom.area <= 0.0:
        raise ConfigError(source, where, "a land polygon with no area")
    return geom


class _SpeedZoneProps(StrictModel):
    max_speed_mps: SpeedLimit


def _check_degrees(coordinates: object, source: str, where: str) -> None:
    """wgs84 positions are [lon, lat] in degrees: lon in [-180, 180], lat in [-90, 90]."""
    stack = [coordinates]
    while stack:
        item = stack.pop()
        if isinstance(item, list) and item and not isinstance(item[0], list):
            lon, lat = item[0], item[1]
            if not (-180.0 <= lon <= 180.0 and -90.0 <= lat <= 90.0):
                raise ConfigError(source, f"{where}.geometry.coordinates",
                                  f"position {item!r:.60} is not [lon, lat] in degrees "
                                  "(lon in [-180, 180], lat in [-90, 90])")
        elif isinstance(item, list):
            stack.extend(item)


def _projected(geometry: dict, origin: Origin, source: str, where: str) -> dict:
    def walk(node):
        if isinstance(node, list) and node and isinstance(node[0], (int, float)):
            x, y = project_wgs84(float(node[0]), float(node[1]), origin)
            if max(abs(x), abs(y)) > MAX_COORDINATE_M:
                raise ConfigError(source, f"{where}.geometry.coordinates",
                                  f"position {node!r:.60} is {max(abs(x), abs(y)):.0f} m from the origin, more than "
                                  f"the {MAX_COORDINATE_M:.0f} m the tangent-plane projection is used for")
            return [x, y]
        return [walk(child) for child in node]

    return {"type": geometry["type"], "coordinates": walk(geometry["coordinates"])}


def conservative_outline(land: shapely.Geometry, tolerance_m: float) -> shapely.Geometry | None:
    """An outline of ``land`` with few vertices that contains it: shapely's ``simplify``
    (Douglas-Peucker, topology preserved) at ``tolerance_m``, grown by a buffer of about that
    radius so it covers every point of the original.  The cover is checked, not assumed (GEOS's
    topology-preserving simplifier may stray a little beyond its tolerance): the radius grows
    by half, at most twice, until it holds; None when it still does not (the caller keeps the
    land as it is).  The outline only adds water to the land, so a route planned on it keeps
    at least its measured clearance from the true land; what it costs is room (2-3 x
    ``tolerance_m`` per shore, docs/safety.md), never safety."""
    simplified = shapely.simplify(land, tolerance_m, preserve_topology=True)
    # a buffer's round joins are chords of OUTLINE_QUAD_SEGS per quarter circle: they stay
    # cos(pi / (4 segs)) of the radius out, so the radius is divided by that
    radius = tolerance_m / math.cos(math.pi / (4 * OUTLINE_QUAD_SEGS)) + 2.0 * MAP_GRID_M
    for _ in range(3):
        grown = shapely.set_precision(simplified.buffer(radius, quad_segs=OUTLINE_QUAD_SEGS), MAP_GRID_M)
        if grown.is_valid and grown.covers(land):
            return grown
        radius *= 1.5
    return None


def as_polygons(geom: shapely.Geometry) -> list[Polygon]:
    """The polygons of a (multi)polygon geometry."""
    if isinstance(geom, Polygon):
        return [geom]
    return [g for g in getattr(geom, "geoms", []) if isinstance(g, Polygon)]
