"""Scenario files: the one file a user edits to try a harbour (safe YAML, strict keys).

::

    scenario:
      name: south_harbour
      map: ../maps/helsinki_south_harbour.geojson   # relative to this file
      vessel: ropax_ferry                            # name in config/vessels or a path
      start: {x_east_m: 0.0, y_north_m: -1500.0, heading_nautical_deg: 350.0}
      berth: {x_east_m: ..., y_north_m: ..., heading_nautical_deg: ...}
      disturbances: {current: {...}, wind: {...}, bias: {...}, noise: {...}, seed: 0}
      guidance: {safety_margin_m: 10.0}              # any guidance parameter
      navigation: {estimator.enabled: true}          # any navigation parameter (ship-gnc run)
      limits: {time_s: 3000.0}

Poses are in the map's local frame (metres east and north of its origin), or, for any
map, as ``lat_deg``/``lon_deg``.  **Headings are nautical**: degrees clockwise from north
(0 = north, 90 = east), as on a chart; they are converted to ROS yaw here, once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from ship_gnc_common import frames
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.safe_yaml import load_yaml_file
from ship_guidance.harbour_map import HarbourMap, load_map, project_wgs84

TOP = {"name", "description", "map", "land_property", "land_values", "vessel", "start", "berth",
       "disturbances", "guidance", "navigation", "limits"}
REQUIRED = {"name", "map", "vessel", "start", "berth"}
DISTURBANCE_KEYS = {
    "current": {"speed_mps", "set_toward_deg", "variation_sigma_mps", "variation_time_constant_s"},
    "wind": {"speed_mps", "from_deg", "air_density_kg_m3"},
    "bias": {"force_north_n", "force_east_n", "moment_down_nm"},
    "noise": {"enabled", "position_sigma_m", "heading_sigma_deg", "velocity_sigma_mps", "yaw_rate_sigma_degps"},
}


@dataclass(frozen=True)
class Scenario:
    """A loaded scenario; poses in the ENU map frame with ROS yaw (radians)."""

    name: str
    source: str
    map_path: Path
    harbour: HarbourMap
    vessel: str
    start: tuple[float, float, float]
    berth: tuple[float, float, float]
    plant_overrides: dict[str, object] = field(default_factory=dict)
    guidance_overrides: dict[str, object] = field(default_factory=dict)
    navigation_overrides: dict[str, object] = field(default_factory=dict)  # checked by who starts the node
    time_limit_s: float = 3000.0
    time_limit_given: bool = True  # False: no limits.time_s; the mission derives one from route and schedule
    land_property: str = "kind"
    land_values: tuple[str, ...] = ("land", "obstacle")


def load_scenario(path: str | Path) -> Scenario:
    """Load, check every key, load the map; errors name the file and key."""
    path = Path(path)
    source = str(path)
    doc = load_yaml_file(path)
    if not isinstance(doc, dict) or set(doc) != {"scenario"} or not isinstance(doc["scenario"], dict):
        raise ConfigError(source, "", "expected one top-level mapping 'scenario'")
    raw = doc["scenario"]
    for key in sorted(set(raw) - TOP):
        raise ConfigError(source, f"scenario.{key}", f"unknown key (known: {sorted(TOP)})")
    for key in sorted(REQUIRED - set(raw)):
        raise ConfigError(source, f"scenario.{key}", "missing key")
    map_path = (path.parent / str(raw["map"])).resolve()
    land_property = str(raw.get("land_property", "kind"))
    land_values = tuple(str(v) for v in raw.get("land_values", ["land", "obstacle"]))
    harbour = load_map(map_path, land_property, land_values)
    start = _pose(raw["start"], harbour, source, "scenario.start")
    berth = _pose(raw["berth"], harbour, source, "scenario.berth")
    plant = _disturbances(raw.get("disturbances", {}) or {}, source)
    guidance, navigation = (_overrides(raw, section, source) for section in ("guidance", "navigation"))
    limits = raw.get("limits", {}) or {}
    if not isinstance(limits, dict) or set(limits) - {"time_s"}:
        raise ConfigError(source, "scenario.limits", "only 'time_s' is known")
    time_limit = float(limits.get("time_s", 3000.0))
    if not time_limit > 0.0:
        raise ConfigError(source, "scenario.limits.time_s", "must be > 0")
    return Scenario(name=str(raw["name"]), source=source, map_path=map_path, harbour=harbour,
                    vessel=str(raw["vessel"]), start=start, berth=berth, plant_overrides=plant,
                    guidance_overrides=guidance, navigation_overrides=navigation, time_limit_s=time_limit,
                    time_limit_given="time_s" in limits,
                    land_property=land_property, land_values=land_values)


def _overrides(raw: dict, section: str, source: str) -> dict[str, object]:
    """The optional ``section`` of parameter overrides (names flat, dotted: ``estimator.enabled``)."""
    values = raw.get(section, {}) or {}
    if not isinstance(values, dict):
        raise ConfigError(source, f"scenario.{section}", f"expected a mapping of {section} parameters")
    return {str(k): v for k, v in values.items()}


def _pose(raw: object, harbour: HarbourMap, source: str, key: str) -> tuple[float, float, float]:
    if not isinstance(raw, dict):
        raise ConfigError(source, key, "expected a mapping")
    allowed = {"x_east_m", "y_north_m", "lat_deg", "lon_deg", "heading_nautical_deg"}
    for name in sorted(set(raw) - allowed):
        hint = " (headings here are nautical: heading_nautical_deg)" if "yaw" in name or "heading" in name else ""
        raise ConfigError(source, f"{key}.{name}", f"unknown key{hint}")
    if "heading_nautical_deg" not in raw:
        raise ConfigError(source, f"{key}.heading_nautical_deg", "missing key (degrees clockwise from north)")
    local = {"x_east_m", "y_north_m"} <= set(raw)
    geodetic = {"lat_deg", "lon_deg"} <= set(raw)
    if local == geodetic:
        raise ConfigError(source, key, "give either x_east_m and y_north_m or lat_deg and lon_deg")
    try:
        values = {k: float(v) for k, v in raw.items()}
    except (TypeError, ValueError):
        raise ConfigError(source, key, "positions and heading must be numbers") from None
    if not all(math.isfinite(v) for v in values.values()):
        raise ConfigError(source, key, "positions and heading must be finite")
    if local:
        x, y = values["x_east_m"], values["y_north_m"]
    else:
        x, y = project_wgs84(values["lon_deg"], values["lat_deg"], harbour.origin)
    yaw = frames.ned_heading_to_enu_yaw(math.radians(values["heading_nautical_deg"]))
    return (x, y, yaw)


def _disturbances(raw: object, source: str) -> dict[str, object]:
    """Plant parameter overrides (names as in config/ship_gnc.yaml) from the scenario."""
    if not isinstance(raw, dict):
        raise ConfigError(source, "scenario.disturbances", "expected a mapping")
    out: dict[str, object] = {}
    for group, values in raw.items():
        if group == "seed":
            out["seed"] = int(values)
            continue
        if group not in DISTURBANCE_KEYS:
            raise ConfigError(source, f"scenario.disturbances.{group}", f"unknown (known: {sorted(DISTURBANCE_KEYS)})")
        if not isinstance(values, dict):
            raise ConfigError(source, f"scenario.disturbances.{group}", "expected a mapping")
        for name, value in values.items():
            if name not in DISTURBANCE_KEYS[group]:
                raise ConfigError(source, f"scenario.disturbances.{group}.{name}", "unknown key")
            out[f"{group}.{name}"] = value if isinstance(value, bool) else float(value)
    return out
