"""Schemas of the files guidance owns: scenarios (YAML) and harbour maps (GeoJSON).

Built from :mod:`ship_gnc_common.schemas` (strict types, finiteness, ranges, one-line
errors).  What needs the loaded map (start and berth inside its extent, valid polygons)
is checked by the loaders after these models pass.
"""

from __future__ import annotations

from typing import Annotated, Any, Literal

from pydantic import BaseModel, BeforeValidator, ConfigDict, Field, model_validator

from ship_gnc_common.schemas import (
    ANGLE_DEG,
    PLANT_RANGES,
    SEED_RANGE,
    Flag,
    Integer,
    Number,
    StrictModel,
    Text,
)

# ---- limits -----------------------------------------------------------------------------
MAX_COORDINATE_M = 200_000.0  # |x|, |y| of any local map coordinate and of start and berth:
# the tangent-plane projection is meant for a harbour's few km, not for a continent
EXTENT_MARGIN_M = 5_000.0  # start and berth: within the map's bounds grown by this on every side
MAX_MAP_BYTES = 32 << 20  # 32 MiB of GeoJSON
MAX_MAP_VERTICES = 200_000  # positions over all features
MAX_FEATURES = 20_000
MAX_SPEED_LIMIT_MPS = 30.0  # a speed zone's max_speed_mps: (0, 30] m/s (58 kn)
MAX_TIME_LIMIT_S = 1.0e6  # scenario.limits.time_s: (0, 1e6] s (11.6 days)
MAX_APPROACH_LENGTH_M = 20_000.0


# ---- scenario ---------------------------------------------------------------------------

def _range(name: str) -> Any:
    lo, hi, unit = PLANT_RANGES[name]
    return Number(lo, hi, unit)


# Optional keys are ``= None`` without ``| None``: an absent key is None, an explicit null is
# refused like any other wrong type (a null that silently means "default" hides mistakes).


class Current(StrictModel):
    speed_mps: _range("current.speed_mps") = None
    set_toward_deg: _range("current.set_toward_deg") = None
    variation_sigma_mps: _range("current.variation_sigma_mps") = None
    variation_time_constant_s: _range("current.variation_time_constant_s") = None


class Wind(StrictModel):
    speed_mps: _range("wind.speed_mps") = None
    from_deg: _range("wind.from_deg") = None
    air_density_kg_m3: _range("wind.air_density_kg_m3") = None


class Bias(StrictModel):
    force_north_n: _range("bias.force_north_n") = None
    force_east_n: _range("bias.force_east_n") = None
    moment_down_nm: _range("bias.moment_down_nm") = None


class Noise(StrictModel):
    enabled: Flag() = None
    position_sigma_m: _range("noise.position_sigma_m") = None
    heading_sigma_deg: _range("noise.heading_sigma_deg") = None
    velocity_sigma_mps: _range("noise.velocity_sigma_mps") = None
    yaw_rate_sigma_degps: _range("noise.yaw_rate_sigma_degps") = None


class Disturbances(StrictModel):
    current: Current = None
    wind: Wind = None
    bias: Bias = None
    noise: Noise = None
    seed: Integer(*SEED_RANGE) = None

    def plant_parameters(self) -> dict[str, object]:
        """As flat plant parameter names (``current.speed_mps``), only what the file sets."""
        out: dict[str, object] = {}
        for group in ("current", "wind", "bias", "noise"):
            section = getattr(self, group)
            if section is not None:
                out.update({f"{group}.{k}": v for k, v in section.model_dump().items() if v is not None})
        if self.seed is not None:
            out["seed"] = self.seed
        return out


Coordinate = Number(-MAX_COORDINATE_M, MAX_COORDINATE_M, "m")
Heading = Number(*ANGLE_DEG)


class Pose(StrictModel):
    """Local metres or geodetic degrees, and a nautical heading."""

    x_east_m: Coordinate = None
    y_north_m: Coordinate = None
    lat_deg: Number(-90.0, 90.0, "deg") = None
    lon_deg: Number(-180.0, 180.0, "deg") = None
    heading_nautical_deg: Heading

    @model_validator(mode="before")
    @classmethod
    def _nautical_hint(cls, data: object) -> object:
        if isinstance(data, dict):
            for name in data:
                if name not in cls.model_fields and ("yaw" in str(name) or "heading" in str(name)):
                    raise ValueError(f"{name}: unknown key (headings here are nautical: heading_nautical_deg)")
        return data

    @model_validator(mode="after")
    def _one_position(self) -> Pose:
        local = self.x_east_m is not None and self.y_north_m is not None
        geodetic = self.lat_deg is not None and self.lon_deg is not None
        partial = sum(v is not None for v in (self.x_east_m, self.y_north_m, self.lat_deg, self.lon_deg))
        if local == geodetic or partial != 2:
            raise ValueError("give either x_east_m and y_north_m or lat_deg and lon_deg")
        return self


class Berth(Pose):
    approach: Literal["ahead", "astern"] = "ahead"  # astern: the last leg is sailed stern first
    approach_length_m: Number(0.0, MAX_APPROACH_LENGTH_M, "m", lo_open=True) = None


class Limits(StrictModel):
    time_s: Number(0.0, MAX_TIME_LIMIT_S, "s", lo_open=True) = 3000.0


ParamScalar = Any  # a parameter override: its type is checked against config/ship_gnc.yaml


def _overrides(value: object) -> object:
    """A section of parameter overrides: a mapping (nested mappings flatten to dotted names)."""
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise ValueError(f"expected a mapping of parameter names to values, got {value!r:.60}")
    return value


Overrides = Annotated[dict[str, ParamScalar], BeforeValidator(_overrides)]


def _optional_mapping(value: object) -> object:
    return {} if value is None else value


class ScenarioBody(StrictModel):
    name: Text(300)
    description: Text(1000) = None
    map: Text(4096)
    land_property: Text(100) = "kind"
    land_values: Annotated[list[Text(100)], Field(min_length=1, max_length=50)] = ["land", "obstacle"]
    # the map's features these match ("key" or "key=value") are counted and listed, not used
    map_ignore: Annotated[list[Text(201)], Field(max_length=100)] = []
    vessel: Text(4096)
    start: Pose
    berth: Berth
    disturbances: Annotated[Disturbances, BeforeValidator(_optional_mapping)] = Disturbances()
    guidance: Overrides = {}
    navigation: Overrides = {}
    mpc: Overrides = {}
    plant: Overrides = {}
    limits: Annotated[Limits, BeforeValidator(_optional_mapping)] = Limits()


class ScenarioFile(StrictModel):
    scenario: ScenarioBody


# ---- harbour maps (GeoJSON) -------------------------------------------------------------

def _finite_coordinate(value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"expected a number (a coordinate), got {value!r:.60}")
    number = float(value)
    if not abs(number) <= MAX_COORDINATE_M:  # also refuses NaN
        raise ValueError(f"{value!r:.60} is outside the accepted range [-{MAX_COORDINATE_M:g}, "
                         f"{MAX_COORDINATE_M:g}] (m, or degrees in a wgs84 map)")
    return number


def _position(value: object) -> object:
    if not isinstance(value, list) or not 2 <= len(value) <= 3:
        raise ValueError(f"a position is a list of 2 (or 3) numbers, got {value!r:.60}")
    return value


def _ring(value: object) -> object:
    if not isinstance(value, list) or len(value) < 4:
        raise ValueError("a polygon ring needs at least 4 positions (GeoJSON rings repeat their first position last)")
    if value[0] != value[-1]:
        raise ValueError("the ring is not closed (GeoJSON rings repeat their first position last)")
    return value


def _non_empty(what: str) -> Any:
    def check(value: object) -> object:
        if isinstance(value, list) and not value:
            raise ValueError(f"no {what}: an empty geometry would vanish from the map")
        return value
    return BeforeValidator(check)


Position = Annotated[list[Annotated[float, BeforeValidator(_finite_coordinate)]], BeforeValidator(_position)]
Line = Annotated[list[Position], Field(min_length=2)]
Ring = Annotated[list[Position], BeforeValidator(_ring)]
PolygonRings = Annotated[list[Ring], _non_empty("rings")]


class Geometry(BaseModel):
    """GeoJSON geometry; foreign members (e.g. ``bbox``) are allowed, as GeoJSON allows."""

    model_config = ConfigDict(strict=True, extra="allow", frozen=True)


class PointGeometry(Geometry):
    type: Literal["Point"]
    coordinates: Position


class MultiPointGeometry(Geometry):
    type: Literal["MultiPoint"]
    coordinates: Annotated[list[Position], _non_empty("points")]


class LineStringGeometry(Geometry):
    type: Literal["LineString"]
    coordinates: Line


class MultiLineStringGeometry(Geometry):
    type: Literal["MultiLineString"]
    coordinates: Annotated[list[Line], _non_empty("lines")]


class PolygonGeometry(Geometry):
    type: Literal["Polygon"]
    coordinates: PolygonRings


class MultiPolygonGeometry(Geometry):
    type: Literal["MultiPolygon"]
    coordinates: Annotated[list[PolygonRings], _non_empty("polygons")]


GEOMETRIES: dict[str, type[Geometry]] = {
    "Point": PointGeometry, "MultiPoint": MultiPointGeometry, "LineString": LineStringGeometry,
    "MultiLineString": MultiLineStringGeometry, "Polygon": PolygonGeometry, "MultiPolygon": MultiPolygonGeometry,
}


class Origin(StrictModel):
    lat_deg: Number(-90.0, 90.0, "deg")
    lon_deg: Number(-180.0, 180.0, "deg")


class MapMeta(StrictModel):
    """The ``ship_gnc`` member: the frame, the origin, and free text."""

    frame: Literal["local", "wgs84"]
    origin: Origin
    description: Text(2000) = None
    note: Text(2000) = None
    source: Text(2000) = None
    name: Text(200) = None
    # ignore rules ("key" or "key=value"): features they match are counted and listed, not used
    ignore: Annotated[list[Text(201)], Field(max_length=100)] = None


class Feature(BaseModel):
    """A GeoJSON Feature: the geometry is checked by its type (see :data:`GEOMETRIES`)."""

    model_config = ConfigDict(strict=True, extra="allow", frozen=True)
    type: Literal["Feature"]
    geometry: dict
    properties: dict | None = None


class FeatureCollection(BaseModel):
    model_config = ConfigDict(strict=True, extra="allow", frozen=True)
    type: Literal["FeatureCollection"]
    ship_gnc: MapMeta
    features: Annotated[list[Any], Field(max_length=MAX_FEATURES)]


class PlainFeatureCollection(BaseModel):
    """An RFC 7946 FeatureCollection without a ``ship_gnc`` member (read as WGS84)."""

    model_config = ConfigDict(strict=True, extra="allow", frozen=True)
    type: Literal["FeatureCollection"]
    features: Annotated[list[Any], Field(max_length=MAX_FEATURES)]


SpeedLimit = Number(0.0, MAX_SPEED_LIMIT_MPS, "m/s", lo_open=True)
