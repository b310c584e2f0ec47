"""Every node's settings built from the stack's parameters exactly as each node will build
them at its own start-up, so a range a node would refuse is refused before any node starts
(exit 2) instead of a node dying at start-up (exit 3).  :func:`ship_gnc_run.stack.check_run_inputs`
(scenario, map, vessel, route, then this) is what ``ship-gnc run`` (graph or ``--direct``, and
a study or sweep before its first case) checks.

No ROS: the corrupted-file tests call it in process.  Any problem is
one :class:`ConfigError` line naming the file, the key and the accepted range; an error
about a parameter the scenario set names the scenario's key (``scenario.mpc.horizon_steps``).
"""

from __future__ import annotations

from ship_gnc_common.errors import ConfigError


def check_node_settings(params) -> None:
    """Build every node's settings from ``params`` (StackParameters) as the node will."""
    from ship_gnc_common.stack_config import default_stack_file
    from ship_mpc.settings import CONTROLLER_KEYS, built_controller, mpc_settings, node_settings
    from ship_navigation.settings import navigation_settings
    from ship_plant.settings import plant_settings

    scenario = params.mission.scenario
    source = str(default_stack_file())  # a value the scenario did not set comes from the stack file
    with ScenarioNamed(scenario, "plant"):
        plant_settings(params.plant, source)
    with ScenarioNamed(scenario, "navigation"):
        navigation_settings(params.navigation, source)
    with ScenarioNamed(scenario, "mpc"):
        node_settings(params.mpc, source)
        settings = mpc_settings(params.mpc, params.mission.vessel, source)
        # built as the node will build it: matrices that cannot be formed fail here, named
        named = [k for k in scenario.mpc_overrides if k.startswith(CONTROLLER_KEYS)]
        built_controller(params.mission.vessel, settings, source,
                         named[0] if named else "mpc weights, input_rate_max_per_s and horizon")
    check_corridor_reach(params, settings.obstacle_rows_per_step > 0, settings.obstacle_margin_max_m, source)


def check_corridor_reach(params, rows: bool, margin_max_m: float, source: str) -> None:
    """Guidance's corridor must reach at least as far past the hull's seed as the MPC's
    obstacle rows hold hull corners inside it (``constraints.obstacle.margin_max_m``): with
    ``corridor.max_half_width_m`` 5 m under an 8 m margin, 81 steps' hard problems were
    infeasible, the soft ones swung the ship, and it struck land at 1370 s (South Harbour,
    direct); 8 m docked (docs/safety.md)."""
    from ship_guidance.safety import safety_settings

    scenario = params.mission.scenario
    with ScenarioNamed(scenario, "guidance"):
        safety = safety_settings(params.guidance, source, scenario)
    reach = safety.corridor.max_half_width_m
    if rows and safety.corridor_enabled and reach < margin_max_m:
        key = "corridor.max_half_width_m"
        where, name = ((scenario.source, f"scenario.guidance.{key}") if key in scenario.guidance_overrides
                       else (source, f"guidance.{key}"))
        raise ConfigError(where, name, f"{reach:g} m is below the MPC's constraints.obstacle.margin_max_m "
                          f"({margin_max_m:g} m), the depth its rows hold hull corners inside the corridor: "
                          f"accepted range [{margin_max_m:g}, 2e5] m")


class ScenarioNamed:
    """Re-raise a node's ConfigError about a parameter the scenario set under the scenario's key."""

    def __init__(self, scenario, node: str) -> None:
        self.scenario, self.node = scenario, node

    def __enter__(self) -> None:
        return None

    def __exit__(self, kind, exc, tb) -> bool:
        if not isinstance(exc, ConfigError):
            return False
        overrides = getattr(self.scenario, f"{self.node}_overrides", {})
        if exc.key in overrides:
            disturbance = exc.key.split(".")[0] in ("current", "wind", "bias", "noise") or exc.key == "seed"
            section = "disturbances" if self.node == "plant" and disturbance else self.node
            raise ConfigError(self.scenario.source, f"scenario.{section}.{exc.key}", exc.problem) from None
        return False
