"""The stack's parameters for one scenario, as every transport starts its nodes with them.

``ship-gnc run`` (the graph), ``docking.launch.py`` (through ``launch_parameters``) and the
direct simulator all call :func:`stack_parameters`: it plans the mission once (cached per map,
start, berth, vessel and guidance parameters), merges the stack file's defaults with the
scenario's overrides, and checks every node's settings as the node will build them, so a
value a node would refuse is refused here, before any node starts.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path

from ship_gnc_common.errors import ConfigError
from ship_gnc_common.param_specs import MAX_SUBSTEPS, check_spec
from ship_gnc_common.stack_config import (
    coerce,
    default_stack_file,
    node_defaults,
    resolve_scenario_file,
    resolve_vessel_file,
)
from ship_gnc_common.stamps import seconds_to_ns
from ship_gnc_model.vessel import load_vessel
from ship_gnc_run.input_check import ScenarioNamed, check_node_settings
from ship_guidance.mission import Mission, build_mission, time_limit
from ship_guidance.scenario import load_scenario


# --- parameters: one construction for both transports ---------------------------------------
@dataclass(frozen=True)
class StackParameters:
    """Every node's parameters for one scenario (the defaults with the scenario's overrides)."""

    scenario_file: Path
    mission: Mission
    plant: dict
    navigation: dict
    mpc: dict
    guidance: dict
    # the overrides alone, as ``ship-gnc run`` passes them to the node processes
    plant_overrides: dict
    navigation_overrides: dict
    mpc_overrides: dict
    guidance_overrides: dict


def _flat(values: Mapping, prefix: str = "") -> dict:
    out = {}
    for key, value in values.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(_flat(value, name + "."))
        else:
            out[name] = value
    return out


def _checked(overrides: Mapping, defaults: dict, source: str, section: str) -> dict:
    out = {}
    for name, value in _flat(overrides).items():
        key = f"scenario.{section}.{name}"
        if name not in defaults:
            raise ConfigError(source, key, f"unknown {section} parameter (see config/ship_gnc.yaml)")
        out[name] = coerce(value, defaults[name], source, key)
        check_spec(section, name, out[name], source, key)
    return out


def _file_key(path: str | Path) -> tuple:
    """Identity of a file's content for the caches below: path, modification time, size."""
    p = Path(path).resolve()
    st = p.stat()
    return (str(p), st.st_mtime_ns, st.st_size)


_DEFAULTS: dict[tuple, dict] = {}
_VESSELS: dict[tuple, object] = {}
_MISSIONS: dict[tuple, Mission] = {}
CACHE_LIMIT = 16  # missions kept (a sweep over start poses plans each one once)


def cached_defaults(node: str) -> dict:
    """``node_defaults(node)`` read once per version of the stack file (a copy each call)."""
    key = (node, _file_key(default_stack_file()))
    if key not in _DEFAULTS:
        _DEFAULTS[key] = node_defaults(node)
    return dict(_DEFAULTS[key])


def cached_vessel(name_or_path: str):
    """``load_vessel`` once per version of the vessel file (vessels are frozen)."""
    key = _file_key(resolve_vessel_file(name_or_path))
    if key not in _VESSELS:
        _VESSELS[key] = load_vessel(resolve_vessel_file(name_or_path))
    return _VESSELS[key]


def cached_mission(scenario_file: Path, guidance_params: dict) -> Mission:
    """The planned mission; the route is planned once per map, start, berth, vessel and
    guidance parameters (what planning reads).  The scenario itself is loaded and checked
    every time, so a case's disturbances, limits and navigation overrides are its own."""
    scenario = load_scenario(scenario_file)
    key = (_file_key(scenario.map_path), scenario.start, scenario.berth, scenario.land_property,
           scenario.land_values, scenario.map_ignore, _file_key(resolve_vessel_file(scenario.vessel)),
           scenario.berth_approach, scenario.approach_length_m, scenario.berth_manoeuvre, scenario.berth_side,
           # a berth "either" side to heads into the case's current: the current is part of the plan
           (scenario.plant_overrides.get("current.speed_mps"), scenario.plant_overrides.get("current.set_toward_deg"))
           if scenario.berth_side == "either" else None,
           tuple(sorted((k, repr(v)) for k, v in scenario.guidance_overrides.items())),
           tuple(sorted((k, repr(v)) for k, v in guidance_params.items() if k != "scenario")))
    hit = _MISSIONS.get(key)
    if hit is not None:  # the time limit is the case's own (its limits, or route and schedule)
        limit, warnings = time_limit(scenario, hit.speed_schedule, hit.settings)
        # the berth as planned (its side may have turned the heading)
        return replace(hit, scenario=replace(scenario, berth=hit.scenario.berth), time_limit_s=limit,
                       warnings=warnings)
    mission = build_mission({**guidance_params, "scenario": str(scenario_file)}, "ship-gnc run")
    if len(_MISSIONS) >= CACHE_LIMIT:
        _MISSIONS.pop(next(iter(_MISSIONS)))
    _MISSIONS[key] = mission
    return mission


def stack_parameters(scenario: str | Path, *, realtime: bool = False,
                     extra: Mapping[str, Mapping] | None = None) -> StackParameters:
    """Plan the mission and build every node's parameters, as ``ship-gnc run`` starts them.

    ``extra`` holds parameter overrides for ``mpc`` and ``plant`` (nested or dotted names),
    checked against config/ship_gnc.yaml like the scenario's own sections.
    """
    scenario_file = resolve_scenario_file(str(scenario))
    guidance_defaults = cached_defaults("guidance")
    mission = cached_mission(scenario_file, guidance_defaults)
    sc = mission.scenario
    extra = extra or {}
    x, y, yaw = sc.start
    plant_defaults, nav_defaults, mpc_defaults = (cached_defaults(n) for n in ("plant", "navigation", "mpc"))
    plant_over = {"vessel": sc.vessel, "start_pose.x_east_m": x, "start_pose.y_north_m": y,
                  "start_pose.yaw_enu_deg": math.degrees(yaw), **sc.plant_overrides,
                  **_checked(extra.get("plant", {}), plant_defaults, sc.source, "plant")}
    nav_over = {"vessel": sc.vessel, "reference.match": "latest" if realtime else "exact",
                **_checked(sc.navigation_overrides, nav_defaults, sc.source, "navigation")}
    mpc_over = {"vessel": sc.vessel, **sc.mpc_overrides,  # the scenario's own mpc section (checked on load)
                **_checked(extra.get("mpc", {}), mpc_defaults, sc.source, "mpc")}
    # the map's digest as checked here: guidance refuses a map file changed since (one map)
    guidance_over = {"scenario": str(scenario_file), "map_sha256": sc.harbour.digest}
    params = StackParameters(scenario_file, mission, {**plant_defaults, **plant_over}, {**nav_defaults, **nav_over},
                             {**mpc_defaults, **mpc_over}, {**guidance_defaults, **guidance_over},
                             plant_over, nav_over, mpc_over, guidance_over)
    check_step_periods(params)
    check_one_vessel(params)
    check_node_settings(params)  # every node's settings as it will build them: ranges refused here
    return params


def stack_warnings(params: StackParameters) -> list[str]:
    """What the user should know before the run starts, in words (printed, never refused)."""
    out = list(params.mission.warnings)
    # every key has its default from config/ship_gnc.yaml: no fallback here to drift from it
    raw = not bool(params.navigation["estimator.enabled"])
    unfiltered = all(float(params.mpc[f"increment_observer.{k}_gain"]) >= 1.0 for k in ("pose", "velocity"))
    if bool(params.plant["noise.enabled"]) and raw and unfiltered:
        out.append("measurement noise with the navigation estimator off and the MPC's increment observer off "
                   "(gains 1, the thesis: raw increments): the velocity-form MPC acts on the noise, and in "
                   "bench/safe_control.py 8 of 9 noise seeds touched the quay this way; set navigation "
                   "estimator.enabled: true or the mpc increment_observer's pose and velocity gains to 0.1")
    return out


def check_one_vessel(params: StackParameters) -> None:
    """Every node models the scenario's vessel (one model of the ship): a scenario whose
    ``mpc: {vessel: ropax_ferry}`` put the ferry's model over a supply vessel's plant ran into
    land.  A model mismatch is studied with ``model_damping_scale`` / ``model_added_mass_scale``."""
    sc = params.mission.scenario
    ship = resolve_vessel_file(sc.vessel).resolve()
    for section in ("plant", "navigation", "mpc"):
        given = str(getattr(params, section)["vessel"])
        if resolve_vessel_file(given).resolve() != ship:
            raise ConfigError(sc.source, f"scenario.{section}.vessel",
                              f"{given!r} is not the scenario's vessel {sc.vessel!r}: every node models the ship "
                              f"it runs (a mismatch is model_damping_scale / model_added_mass_scale)")


def check_step_periods(params: StackParameters) -> None:
    """Start-up check: the plant's control step must be the MPC's Ts (refused by name)."""
    plant_s, mpc_s = float(params.plant["step_period_s"]), float(params.mpc["sample_time_s"])
    if seconds_to_ns(plant_s) != seconds_to_ns(mpc_s):
        raise ConfigError(params.mission.scenario.source, "plant.step_period_s",
                          f"{plant_s:g} s, but the MPC's sample_time_s is {mpc_s:g} s: they must be equal "
                          f"(the MPC's model is discretised at its Ts)")
    for section in ("guidance", "navigation", "mpc"):
        tolerance_s = float(getattr(params, section)["stamp_future_tolerance_s"])
        if seconds_to_ns(tolerance_s) < seconds_to_ns(plant_s):  # a node's clock may trail the plant by a step
            raise ConfigError(params.mission.scenario.source, f"{section}.stamp_future_tolerance_s",
                              f"{tolerance_s:g} s is less than the plant's step_period_s {plant_s:g} s: the "
                              f"node's /clock may trail a measurement by one step, so real inputs would be refused")
    age_limit_s = max(MAX_AGE_STEPS * plant_s, MAX_AGE_S)
    for section, key in AGE_KEYS:
        age_s = float(getattr(params, section)[key])
        if age_s > age_limit_s:
            raise ConfigError(params.mission.scenario.source, f"{section}.{key}",
                              f"{age_s:g} s is more than {age_limit_s:g} s (the larger of {MAX_AGE_STEPS} control "
                              f"steps at step_period_s {plant_s:g} s and {MAX_AGE_S:g} s): an input that old "
                              f"describes another place, and a timeout that long keeps a lost command")
    for section, key in (("plant", "integration_dt_s"), ("navigation", "estimator.integration_dt_s")):
        dt_s = float(getattr(params, section)[key])
        if plant_s / dt_s > MAX_SUBSTEPS:
            raise ConfigError(params.mission.scenario.source, f"{section}.{key}",
                              f"{dt_s:g} s makes {plant_s / dt_s:.3g} sub-steps per {plant_s:g} s control step, "
                              f"more than {MAX_SUBSTEPS:,}: must be >= {plant_s / MAX_SUBSTEPS:g} s")


# ages and timeouts, in control steps at most (issue 18: a ceiling of 1e6 s let a tolerance of
# 11 days switch off the stale and future-stamp checks).  Ten steps is 100 s at the thesis's
# Ts = 10 s, 250 m sailed at 2.5 m/s; the defaults are one to three steps
MAX_AGE_STEPS = 10
MAX_AGE_S = 100.0  # and never less than this (a short Ts keeps the defaults: 30 s at Ts = 1 s)
AGE_KEYS = (("guidance", "stamp_future_tolerance_s"), ("navigation", "stamp_future_tolerance_s"),
            ("mpc", "stamp_future_tolerance_s"), ("mpc", "state_max_age_s"), ("mpc", "constraints.corridor_max_age_s"),
            ("plant", "command_timeout_s"), ("plant", "command_max_age_s"))


def check_run_inputs(scenario: str | Path, *, realtime: bool = False, extra: Mapping[str, Mapping] | None = None):
    """Load and check everything a run of ``scenario`` (a name or a path) needs; returns
    the :class:`StackParameters` the run starts its nodes with."""
    # loaded first on its own: a scenario error is the first thing said, and an error about
    # one of its guidance overrides (raised while planning) is named by the scenario's key
    loaded = load_scenario(resolve_scenario_file(str(scenario)))
    with ScenarioNamed(loaded, "guidance"):
        return stack_parameters(scenario, realtime=realtime, extra=extra)
