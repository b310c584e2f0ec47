"""Harbour maps from GeoJSON: land polygons and quays in the local ``map`` frame (ENU, m).

A map is a GeoJSON FeatureCollection with a ``ship_gnc`` member that declares its frame::

    "ship_gnc": {"frame": "local", "origin": {"lat_deg": 60.16, "lon_deg": 24.95}}
    "ship_gnc": {"frame": "wgs84", "origin": {"lat_deg": 60.16, "lon_deg": 24.95}}

``local`` coordinates are metres east and north of the origin; ``wgs84`` ones are
``[lon, lat]`` degrees, projected here to the local tangent plane at the origin (WGS84
radii of curvature; good to about 1e-4 of the distance over a harbour's few km).

Land and fixed obstacles are Polygons/MultiPolygons whose ``properties[land_property]``
is one of ``land_values`` (default ``kind: land | obstacle``), so an OpenStreetMap export
loads once its land features are marked.  Quays are LineStrings with ``kind: quay``.
Every bad feature is refused by index and name: unclosed or self-intersecting rings,
unknown geometry, an empty map.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import shapely
from shapely.geometry import LineString, MultiPolygon, Polygon, shape
from shapely.validation import explain_validity

from ship_gnc_common.errors import ConfigError

SUPPORTED = {"Polygon", "MultiPolygon", "LineString", "MultiLineString", "Point", "MultiPoint"}
MAP_GRID_M = 1e-3  # map coordinates are snapped to this grid (metres) when a map is loaded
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
             land_values: tuple[str, ...] = ("land", "obstacle")) -> HarbourMap:
    """Load and validate a GeoJSON harbour map (JSON only: nothing is evaluated)."""
    path = Path(path)
    source = str(path)
    if not path.is_file():
        raise ConfigError(source, "", "map file does not exist")
    try:
        doc = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(source, "", f"not valid GeoJSON (JSON error: {exc})") from None
    return map_from_geojson(doc, source, land_property, land_values)


def map_from_geojson(doc: object, source: str, land_property: str = "kind",
                     land_values: tuple[str, ...] = ("land", "obstacle")) -> HarbourMap:
    """Build a :class:`HarbourMap` from a parsed GeoJSON document."""
    if not isinstance(doc, dict) or doc.get("type") != "FeatureCollection":
        raise ConfigError(source, "type", "a map must be a GeoJSON FeatureCollection")
    meta = doc.get("ship_gnc")
    if not isinstance(meta, dict) or meta.get("frame") not in ("local", "wgs84"):
        raise ConfigError(source, "ship_gnc.frame", "declare the frame: \"local\" (metres) or \"wgs84\"")
    origin_raw = meta.get("origin")
    try:
        origin = Origin(float(origin_raw["lat_deg"]), float(origin_raw["lon_deg"]))
    except (TypeError, KeyError, ValueError):
        raise ConfigError(source, "ship_gnc.origin", "needs lat_deg and lon_deg (numbers)") from None
    features = doc.get("features")
    if not isinstance(features, list) or not features:
        raise ConfigError(source, "features", "the map is empty: no features")
    wgs84 = meta["frame"] == "wgs84"
    land_parts, quays, names = [], [], []
    for index, feature in enumerate(features):
        where = f"features[{index}]"
        if not isinstance(feature, dict) or not isinstance(feature.get("geometry"), dict):
            raise ConfigError(source, where, "not a GeoJSON Feature with a geometry")
        props = feature.get("properties") or {}
        name = str(props.get("name", f"#{index}"))
        where = f"{where} ('{name}')"
        kind = props.get(land_property)
        geometry = feature["geometry"]
        gtype = geometry.get("type")
        if gtype not in SUPPORTED:
            raise ConfigError(source, where, f"unsupported geometry type {gtype!r} (supported: {sorted(SUPPORTED)})")
        _check_rings(geometry, source, where)
        if wgs84:
            geometry = _projected(geometry, origin)
        try:
            geom = shape(geometry)
        except (ValueError, TypeError, AttributeError, shapely.errors.GeometryTypeError) as exc:
            raise ConfigError(source, where, f"invalid geometry: {exc}") from None
        if gtype in ("Polygon", "MultiPolygon") and kind in land_values:
            if not geom.is_valid:
                raise ConfigError(source, where, f"invalid polygon: {explain_validity(geom)}")
            land_parts.append(geom)
            names.append(name)
        elif gtype == "LineString" and kind == "quay":
            if geom.length <= 0.0:
                raise ConfigError(source, where, "a quay needs two distinct points")
            quays.append(geom)
        # anything else is not marked as land or quay (e.g. the rest of an OSM export): ignored
    if not land_parts and not quays:
        raise ConfigError(source, "features", f"no land: mark polygons with {land_property}: {list(land_values)}")
    # on a 1 mm grid: vertices closer than that (e.g. 5e-324 apart, found by the property
    # tests) make GEOS's distance and union divide by zero; a millimetre is far below any
    # map's accuracy
    land = shapely.union_all(land_parts, grid_size=MAP_GRID_M) if land_parts else MultiPolygon()
    quays = [shapely.set_precision(q, MAP_GRID_M) for q in quays]
    return HarbourMap(land=land, quays=quays, origin=origin, source=source, names=names)


def _check_rings(geometry: dict, source: str, where: str) -> None:
    """Polygon rings must be closed (first == last) with at least 4 positions."""
    gtype = geometry.get("type")
    coords = geometry.get("coordinates")
    polygons = [coords] if gtype == "Polygon" else coords if gtype == "MultiPolygon" else []
    for p_index, rings in enumerate(polygons or []):
        for r_index, ring in enumerate(rings or []):
            if not isinstance(ring, (list, tuple)) or len(ring) < 4 or list(ring[0]) != list(ring[-1]):
                raise ConfigError(source, where, f"polygon {p_index} ring {r_index} is not closed "
                                                 "(GeoJSON rings repeat their first position last)")


def _projected(geometry: dict, origin: Origin) -> dict:
    def walk(node):
        if isinstance(node, list) and node and isinstance(node[0], (int, float)):
            return list(project_wgs84(float(node[0]), float(node[1]), origin))
        return [walk(child) for child in node]

    return {"type": geometry["type"], "coordinates": walk(geometry["coordinates"])}


def as_polygons(geom: shapely.Geometry) -> list[Polygon]:
    """The polygons of a (multi)polygon geometry."""
    if isinstance(geom, Polygon):
        return [geom]
    return [g for g in getattr(geom, "geoms", []) if isinstance(g, Polygon)]
