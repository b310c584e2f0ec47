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
      mpc: {weights_preset: thesis}                  # any MPC parameter
      plant: {model.thruster_rate_limit: true}       # any plant parameter but vessel/start_pose
      limits: {time_s: 3000.0}

The berth may say how it is approached: ``approach: ahead | astern`` (astern: the last leg
is sailed stern first, as ro-pax ferries berth at a ramp) and ``approach_length_m`` (the
length of that leg; default from the guidance parameters); how it ends, ``manoeuvre: auto |
line | alongside`` (default: guidance ``berthing.manoeuvre``), and which side lies to the
quay, ``side: port | starboard | either`` (the heading given or its reverse; ``either``: into
the scenario's current).  See :mod:`ship_guidance.berthing`.

Every key is validated by :class:`ship_guidance.file_schemas.ScenarioFile` (strict types,
finite values in physical ranges); the override sections against the parameters of
``config/ship_gnc.yaml`` (names and types).  Start and berth may lie anywhere the schema's
coordinate range allows: a start far out at sea gets an open-sea leg to the map (the
planner); only a start or berth on land or inside an obstacle is refused (by the planner,
naming the place).  Errors are one line naming the file and the key.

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
from ship_gnc_common.param_specs import check_spec
from ship_gnc_common.safe_yaml import load_yaml_file
from ship_gnc_common.schemas import validate
from ship_gnc_common.stack_config import coerce, flatten, resolve_vessel_file
from ship_guidance.file_schemas import MAX_COORDINATE_M, Pose, ScenarioFile
from ship_guidance.harbour_map import HarbourMap, load_map, project_wgs84
from ship_guidance.map_features import check_ignore_rules

OVERRIDE_SECTIONS = ("guidance", "navigation", "mpc", "plant")
# set by the scenario's own keys (vessel, start), so an override section may not set them
RESERVED = {"guidance": {"scenario"}, "navigation": {"vessel"}, "mpc": {"vessel"},
            "plant": {"vessel", "start_pose.x_east_m", "start_pose.y_north_m", "start_pose.yaw_enu_deg"}}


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
    plant_overrides: dict[str, object] = field(default_factory=dict)  # disturbances + the plant section
    guidance_overrides: dict[str, object] = field(default_factory=dict)
    navigation_overrides: dict[str, object] = field(default_factory=dict)
    mpc_overrides: dict[str, object] = field(default_factory=dict)
    time_limit_s: float = 3000.0
    time_limit_given: bool = True  # False: no limits.time_s; the mission may derive one from the route
    land_property: str = "kind"
    land_values: tuple[str, ...] = ("land", "obstacle")
    map_ignore: tuple[str, ...] = ()
    berth_approach: str = "ahead"  # ahead | astern: how the last leg onto the berth is sailed
    approach_length_m: float | None = None  # that leg's length; None: the guidance parameter
    berth_manoeuvre: str | None = None  # auto | line | alongside; None: the guidance parameter
    berth_side: str | None = None  # port | starboard | either; None: the heading as given


def _check_path_text(text: str, source: str, key: str) -> None:
    """A file name the system can take: no NUL byte and no lone surrogate (either raised from
    pathlib, a ValueError or UnicodeEncodeError traceback, before this check)."""
    if "\x00" in text:
        raise ConfigError(source, key, "a file name cannot hold a NUL character")
    try:
        text.encode("utf-8")
    except UnicodeEncodeError:
        raise ConfigError(source, key, f"{text.encode('utf-8', 'backslashreplace').decode()!r} is not a file name "
                                       "(a lone surrogate: not valid UTF-8)") from None


def load_scenario(path: str | Path) -> Scenario:
    """Load, check every key, load the map; errors name the file and key."""
    path = Path(path)
    source = str(path)
    doc = load_yaml_file(path)
    if not isinstance(doc, dict) or set(doc) != {"scenario"} or not isinstance(doc["scenario"], dict):
        raise ConfigError(source, "", "expected one top-level mapping 'scenario'")
    body = validate(ScenarioFile, doc, source).scenario
    for key, text in (("scenario.map", body.map), ("scenario.vessel", body.vessel)):
        _check_path_text(text, source, key)
    map_path = (path.parent / body.map).resolve()
    if not map_path.is_file():
        raise ConfigError(source, "scenario.map", f"map file {map_path} does not exist (paths are relative to "
                                                  "the scenario file)")
    vessel_file = resolve_vessel_file(body.vessel)
    if not vessel_file.is_file():
        raise ConfigError(source, "scenario.vessel", f"vessel file {vessel_file} does not exist (a name in "
                                                     "config/vessels or a path to a vessel YAML)")
    try:
        ignore = check_ignore_rules(body.map_ignore)
    except ValueError as exc:
        raise ConfigError(source, "scenario.map_ignore", str(exc)) from None
    harbour = load_map(map_path, body.land_property, tuple(body.land_values), ignore)
    start = _pose(body.start, harbour, source, "scenario.start")
    berth = _pose(body.berth, harbour, source, "scenario.berth")
    overrides = {section: _overrides(getattr(body, section), section, source) for section in OVERRIDE_SECTIONS}
    disturbances = body.disturbances.plant_parameters()
    for name in sorted(set(disturbances) & set(overrides["plant"])):
        raise ConfigError(source, f"scenario.plant.{name}", "also set in scenario.disturbances: set it once")
    plant = {**disturbances, **overrides["plant"]}
    return Scenario(name=body.name, source=source, map_path=map_path, harbour=harbour, vessel=body.vessel,
                    start=start, berth=berth, plant_overrides=plant, guidance_overrides=overrides["guidance"],
                    navigation_overrides=overrides["navigation"], mpc_overrides=overrides["mpc"],
                    time_limit_s=body.limits.time_s, time_limit_given="time_s" in body.limits.model_fields_set,
                    land_property=body.land_property,
                    land_values=tuple(body.land_values), map_ignore=ignore, berth_approach=body.berth.approach,
                    approach_length_m=body.berth.approach_length_m, berth_manoeuvre=body.berth.manoeuvre,
                    berth_side=body.berth.side)


def load_run_files_scenario(files: list) -> Scenario:
    """The scenario of a run's files (``ship_gnc_common.run_files.RunFile``: scenario, map and
    vessel as a bag carries them) through :func:`load_scenario`, the one checked loader: the
    files are written to a temporary folder, the scenario's ``map`` (and ``vessel``) pointed at
    them.  Errors name ``bag: <role>/<file name>`` and the key."""
    import tempfile

    import yaml

    from ship_gnc_common.safe_yaml import load_yaml_text

    by_role = {f.role: f for f in files}
    if "scenario" not in by_role or "map" not in by_role:
        raise ConfigError("bag", "run_files", "no scenario and map among the run's files")
    shown = {role: f"bag: {role}/{f.name}" for role, f in by_role.items()}
    doc = load_yaml_text(by_role["scenario"].text, shown["scenario"])
    if not isinstance(doc, dict) or not isinstance(doc.get("scenario"), dict):
        raise ConfigError(shown["scenario"], "", "expected one top-level mapping 'scenario'")
    with tempfile.TemporaryDirectory(prefix="ship_gnc_run_files_") as tmp:
        folder = Path(tmp)
        names = {"scenario": folder / "scenario.yaml", "map": folder / "map.geojson", "vessel": folder / "vessel.yaml"}
        doc["scenario"]["map"] = names["map"].name
        names["map"].write_text(by_role["map"].text, encoding="utf-8", errors="surrogatepass")
        if "vessel" in by_role:
            doc["scenario"]["vessel"] = str(names["vessel"])
            names["vessel"].write_text(by_role["vessel"].text, encoding="utf-8", errors="surrogatepass")
        names["scenario"].write_text(yaml.safe_dump(doc, sort_keys=False, allow_unicode=True))
        try:
            return load_scenario(names["scenario"])
        except ConfigError as exc:
            source = next((shown[role] for role, path in names.items() if exc.source == str(path) and role in shown),
                          exc.source)
            raise ConfigError(source, exc.key, exc.problem) from None


def _overrides(values: dict, section: str, source: str) -> dict[str, object]:
    """A section of parameter overrides, names flat and dotted (``estimator.enabled``; nested
    mappings are flattened), each a known parameter of ``section`` in config/ship_gnc.yaml
    with a value of its type."""
    from ship_gnc_common.stack_config import node_defaults

    if not values:
        return {}
    defaults = node_defaults(section)
    out: dict[str, object] = {}
    for name, value in flatten(values).items():
        key = f"scenario.{section}.{name}"
        if name in RESERVED[section]:
            raise ConfigError(source, key, "set by the scenario itself (scenario.vessel, scenario.start), not here")
        if name not in defaults or name == "use_sim_time":
            raise ConfigError(source, key, f"unknown {section} parameter (see config/ship_gnc.yaml)")
        out[name] = coerce(value, defaults[name], source, key)
        check_spec(section, name, out[name], source, key)  # the node's range, here at the check
    return out


def _pose(pose: Pose, harbour: HarbourMap, source: str, key: str) -> tuple[float, float, float]:
    """The pose in the map frame (ROS yaw).  No extent rule: ships come from open sea and a map
    covers the harbour; the schema bounds the coordinates (``MAX_COORDINATE_M``) and a
    geodetic pose is refused where it projects beyond that range."""
    if pose.x_east_m is not None and pose.y_north_m is not None:
        x, y = pose.x_east_m, pose.y_north_m
        names = ("x_east_m", "y_north_m")
    else:
        x, y = project_wgs84(pose.lon_deg, pose.lat_deg, harbour.origin)
        names = ("lon_deg", "lat_deg")
    for name, value in ((names[0], x), (names[1], y)):
        if not (math.isfinite(value) and abs(value) <= MAX_COORDINATE_M):
            raise ConfigError(source, f"{key}.{name}",
                              f"{value:.6g} m from the map origin is outside the accepted range "
                              f"[-{MAX_COORDINATE_M:.0f}, {MAX_COORDINATE_M:.0f}] m (the tangent-plane projection "
                              "is meant for a harbour's approaches)")
    yaw = frames.ned_heading_to_enu_yaw(math.radians(pose.heading_nautical_deg))
    return (x, y, yaw)
