"""Everything ``ship-gnc run`` (and a study, before its first case) checks before any node
starts: scenario, map, vessel, route, and every node's parameters with the scenario's
overrides applied, built exactly as each node will build them at its own start-up.

One function, no ROS: the corrupted-file tests call it in-process, ``ship-gnc run`` calls
it first.  Any problem is one :class:`ConfigError` line naming the file, the key and the
accepted range; the run then exits 2 with nothing started.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

from ship_gnc_common.errors import ConfigError
from ship_gnc_common.stack_config import node_defaults
from ship_guidance.mission import Mission, build_mission

# scenario section that sets a node's parameters (the plant's come from disturbances and plant)
SECTIONS = {"plant": ("disturbances", "plant"), "navigation": ("navigation",), "mpc": ("mpc",)}


@dataclass(frozen=True)
class CheckedRun:
    """The checked inputs of one run: the mission and each node's overrides from the scenario."""

    mission: Mission
    plant: dict[str, object]
    navigation: dict[str, object]
    mpc: dict[str, object]


def check_run_inputs(scenario: str | Path, stack_file: Path | None = None) -> CheckedRun:
    """Load and check everything a run of ``scenario`` (a name or a path) needs."""
    from ship_gnc_common.stack_config import resolve_scenario_file
    from ship_guidance.scenario import load_scenario
    from ship_mpc.settings import mpc_settings, node_settings
    from ship_navigation.settings import navigation_settings
    from ship_plant.settings import plant_settings

    # loaded once here so that an error about a guidance override names the scenario's key
    # (build_mission loads it again: a few ms)
    with _named(load_scenario(resolve_scenario_file(str(scenario))), "guidance"):
        mission = build_mission({**node_defaults("guidance", stack_file), "scenario": str(scenario)}, "ship-gnc run")
    sc = mission.scenario
    x, y, yaw = sc.start
    start = {"start_pose.x_east_m": x, "start_pose.y_north_m": y, "start_pose.yaw_enu_deg": math.degrees(yaw)}
    plant = {**node_defaults("plant", stack_file), "vessel": sc.vessel, **start, **sc.plant_overrides}
    navigation = {**node_defaults("navigation", stack_file), "vessel": sc.vessel, **sc.navigation_overrides}
    mpc = {**node_defaults("mpc", stack_file), "vessel": sc.vessel, **sc.mpc_overrides}
    # an error about a parameter the scenario did not set is about the stack file's value
    from ship_gnc_common.stack_config import default_stack_file

    source = str(stack_file or default_stack_file())
    with _named(sc, "plant"):
        plant_cfg = plant_settings(plant, source)
    with _named(sc, "navigation"):
        navigation_settings(navigation, source)
    with _named(sc, "mpc"):
        node_settings(mpc, source)
        mpc_cfg = mpc_settings(mpc, mission.vessel, source)
    if not math.isclose(mpc_cfg.sample_time_s, plant_cfg.step_period_s, rel_tol=1e-12):
        raise ConfigError(sc.source, "scenario.mpc.sample_time_s",
                          f"the MPC's Ts ({mpc_cfg.sample_time_s:g} s) must equal the plant's step_period_s "
                          f"({plant_cfg.step_period_s:g} s)")
    return CheckedRun(mission=mission, plant=dict(sc.plant_overrides), navigation=dict(sc.navigation_overrides),
                      mpc=dict(sc.mpc_overrides))


class _named:
    """Re-raise a node's ConfigError about a parameter the scenario set with the scenario's key."""

    def __init__(self, scenario, node: str) -> None:
        self.scenario, self.node = scenario, node

    def __enter__(self) -> None:
        return None

    def __exit__(self, kind, exc, tb) -> bool:
        if not isinstance(exc, ConfigError):
            return False
        overrides = getattr(self.scenario, f"{self.node}_overrides")
        if exc.key in overrides:
            group = exc.key.split(".")[0]
            section = "disturbances" if self.node == "plant" and group in ("current", "wind", "bias", "noise") \
                or exc.key == "seed" else self.node
            raise ConfigError(self.scenario.source, f"scenario.{section}.{exc.key}", exc.problem) from None
        return False
