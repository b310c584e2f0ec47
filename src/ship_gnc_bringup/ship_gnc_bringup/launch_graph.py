"""What ``docking.launch.py`` starts: the nodes, their parameter files, the supervisor (no launch, no rclpy).

The parameters are those ``ship-gnc run`` gives its node processes (one place builds them:
:func:`ship_gnc_sim.direct.stack_parameters`, which also plans the route and checks
every file, so a bad scenario fails before any node starts), with a user's ``params_file``
on top.  Each node gets one generated YAML keyed ``/**`` (every namespace, every name: the
file is that node's alone), so the parameters reach a node in any ``namespace``; a key of
the user's file that matches no node of the launch, or a parameter no node declares, is an
error naming the file and the key, never a silent default.

In real time the plant's and the MPC's staleness limits (``command_max_age_s``,
``state_max_age_s``, in simulated seconds) are budgets of wall time: they are scaled by the
real-time factor (at x50, 1 s of wall time is 50 simulated seconds; unscaled, the plant
rejected 43 commands as stale at x50 and docking took 5850 s instead of 4390 s).

The launch also starts ``mission_supervisor``: it judges the run's end from ground truth as
``ship-gnc run`` does and exits with the run's exit code; the launch file ends the launch
with it (``mission_end.py`` beside it).
"""

from __future__ import annotations

import datetime
import math
import re
from dataclasses import dataclass, replace
from pathlib import Path

import yaml

from ship_gnc_common.errors import ConfigError

CLOCK_MODES = ("realtime", "lockstep")
SOURCE = "docking.launch.py"
SUPERVISOR = "supervisor"
# the graph's nodes: (package, executable, name)
GRAPH_NODES = (("ship_gnc_bag", "recorder_node", "recorder"), ("ship_plant", "plant_node", "plant"),
               ("ship_guidance", "guidance_node", "guidance"), ("ship_navigation", "navigation_node", "navigation"),
               ("ship_mpc", "mpc_node", "mpc"))
# simulated-second limits on the age of an input against the node's clock: wall-time budgets in real time
WALL_BUDGET_AGES = {"plant": ("command_max_age_s",), "mpc": ("state_max_age_s",)}
# every node's diagnostics period under the launch (wall s): its heartbeat, as under ship-gnc run
HEARTBEAT_PERIOD_S = 0.5
LOCKSTEP_STATUS_PERIOD_S = 0.1  # as ship-gnc run: a lockstep run lasts seconds
RUN_INFO = "ship_gnc_run.yaml"  # the report reads vessel and berth from it (report.RUN_INFO)
_NAME_TOKEN = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")


@dataclass(frozen=True)
class LaunchNode:
    """One process of the launch: ``package``/``executable`` named ``name``, with its whole
    parameter set (flat dotted names) and, once written, the file that carries it."""

    package: str
    executable: str
    name: str
    parameters: dict
    params_file: str = ""


@dataclass(frozen=True)
class LaunchPlan:
    """Everything the launch file needs: the namespace, the nodes (recorder first), the run directory."""

    namespace: str
    nodes: tuple[LaunchNode, ...]
    run_directory: Path

    def node(self, name: str) -> LaunchNode:
        return next(n for n in self.nodes if n.name == name)

    def as_json(self) -> dict:
        return {"namespace": self.namespace, "run_directory": str(self.run_directory),
                "nodes": [{"package": n.package, "executable": n.executable, "name": n.name,
                           "params_file": n.params_file} for n in self.nodes]}


def default_run_directory(now: datetime.datetime | None = None) -> Path:
    """``runs/launch_<time>`` (relative to where ``ros2 launch`` runs)."""
    now = now or datetime.datetime.now()
    return Path("runs") / f"launch_{now:%Y%m%d_%H%M%S}"


def check_namespace(namespace: str) -> str:
    """The namespace as ROS writes it (``/ship1``, or ``""`` for none); a bad name is refused."""
    text = namespace.strip().strip("/")
    if not text:
        return ""
    for token in text.split("/"):
        if not _NAME_TOKEN.fullmatch(token):
            raise ConfigError(SOURCE, "namespace", f"{namespace!r} is not a ROS namespace (tokens of letters, digits "
                                                   "and '_', not starting with a digit, separated by '/')")
    return "/" + text


def key_matches(key: str, fqn: str) -> bool:
    """Whether a parameter file's node key matches the fully qualified node name ``fqn``
    as rcl matches them: ``name`` is ``/name``, ``*`` stands for one token, ``**`` for any
    number of tokens (``/**`` every node, ``/**/plant`` a plant in any namespace)."""
    pattern = key if key.startswith("/") else "/" + key
    parts = []
    for token in pattern.strip("/").split("/"):
        if token == "**":
            parts.append(r"(?:/[^/]+)*")
        else:
            parts.append("/" + re.escape(token).replace(r"\*", "[^/]+"))
    return re.fullmatch("".join(parts), fqn) is not None


def user_parameters(params_file: str | Path, fqns: dict[str, str]) -> dict[str, dict]:
    """``{node name: {parameter: value}}`` from a user's ROS parameter file, for the nodes
    ``fqns`` (name -> fully qualified name).  Each top-level key must match a node and hold
    ``ros__parameters``; later keys win where two match one node (as rcl applies them)."""
    from ship_gnc_common.safe_yaml import load_yaml_file
    from ship_gnc_common.stack_config import flatten

    source = str(params_file)
    if not Path(params_file).is_file():
        raise ConfigError(source, "params_file", "no such file")
    doc = load_yaml_file(params_file)
    if not isinstance(doc, dict):
        raise ConfigError(source, "", "expected a mapping of node names to ros__parameters")
    out: dict[str, dict] = {name: {} for name in fqns}
    for key, section in doc.items():
        matched = [name for name, fqn in fqns.items() if key_matches(str(key), fqn)]
        if not matched:
            raise ConfigError(source, str(key), "matches no node of this launch (its nodes: "
                              f"{', '.join(fqns.values())}); write /**/<node> to match a node in any namespace")
        if not isinstance(section, dict) or set(section) != {"ros__parameters"} \
                or not isinstance(section["ros__parameters"], dict):
            raise ConfigError(source, str(key), "expected one mapping 'ros__parameters'")
        for name in matched:
            out[name].update(flatten(section["ros__parameters"]))
    return out


def _nested(flat: dict) -> dict:
    """Dotted names back to nested mappings (``a.b: 1`` -> ``a: {b: 1}``), as config/ writes them."""
    tree: dict = {}
    for name, value in flat.items():
        *path, leaf = name.split(".")
        branch = tree
        for part in path:
            branch = branch.setdefault(part, {})
        branch[leaf] = value
    return tree


def params_document(parameters: dict) -> dict:
    """The parameter file of one node: keyed ``/**`` so it reaches the node in any namespace
    (each node gets its own file, so the wildcard never reaches another node)."""
    return {"/**": {"ros__parameters": _nested(parameters)}}


def scaled_ages(section: str, parameters: dict, real_time_factor: float) -> dict:
    """``parameters`` with the section's wall-budget ages multiplied by the real-time factor
    (never below the configured value: slow motion keeps the configured limit)."""
    factor = max(1.0, float(real_time_factor))
    return {**parameters, **{k: float(parameters[k]) * factor for k in WALL_BUDGET_AGES.get(section, ())
                             if k in parameters}}


def graph_relative_topics() -> frozenset[str]:
    """The graph's topics that live in its namespace (``ship_gnc_common.topics``' relative names)."""
    from ship_gnc_common import topics

    return frozenset(v for k, v in vars(topics).items() if k.isupper() and isinstance(v, str)
                     and not k.endswith("_QOS") and not v.startswith("/"))


def namespaced_topics(text: str, namespace: str) -> str:
    """The recorder's ``topics`` list with the graph's own topics moved into ``namespace``
    (``/ship/pose`` -> ``/ship1/ship/pose``); /clock, /diagnostics and other names stay."""
    if not namespace:
        return text
    relative = graph_relative_topics()
    names = [t.strip() for t in text.split(",") if t.strip()]
    return ",".join(f"{namespace}{t}" if t.startswith("/") and t[1:] in relative else t for t in names)


def launch_plan(scenario: str, clock_mode: str = "lockstep", real_time_factor: float = 1.0,
                bag_directory: str | Path | None = None, record: bool = True, namespace: str = "",
                params_file: str | Path | None = None, use_sim_time: bool = True,
                run_directory: str | Path | None = None) -> LaunchPlan:
    """The launch's processes and every parameter they get (nothing written yet)."""
    from ship_gnc_common.param_specs import section_specs
    from ship_gnc_common.stack_config import check_known, coerce
    from ship_gnc_run.input_check import check_node_settings
    from ship_gnc_run.stack import cached_defaults, cached_vessel, check_step_periods, stack_parameters
    from ship_guidance.safety import safety_settings

    if clock_mode not in CLOCK_MODES:
        raise ConfigError(SOURCE, "clock_mode", f"must be one of {list(CLOCK_MODES)}, got {clock_mode!r}")
    if not (math.isfinite(real_time_factor) and real_time_factor > 0.0):
        raise ConfigError(SOURCE, "real_time_factor", f"must be a finite number > 0, got {real_time_factor!r}")
    if not use_sim_time:
        raise ConfigError(SOURCE, "use_sim_time", "false is not possible: the plant's /clock is this graph's "
                                                  "only time (every stamp is simulated time)")
    ns = check_namespace(namespace)
    realtime = clock_mode == "realtime"
    run_dir = Path(run_directory) if run_directory else (Path(bag_directory).parent if bag_directory
                                                         else default_run_directory())
    bag = Path(bag_directory) if bag_directory else run_dir / "bag"
    if record and bag.exists() and any(bag.iterdir()):
        raise ConfigError(str(bag), "bag_directory", "a bag is already there; choose another")
    stack = stack_parameters(scenario, realtime=realtime)
    names = [name for _, _, name in GRAPH_NODES if record or name != "recorder"]
    fqns = {name: f"{ns}/{name}" for name in names}
    given = user_parameters(params_file, fqns) if params_file else {name: {} for name in names}
    # what the launch sets itself (the scenario's vessel and start, the run's clock): a user's
    # file may not set it too (one of the two would be silently ignored)
    fixed = {"plant": dict(stack.plant_overrides), "guidance": dict(stack.guidance_overrides),
             "navigation": dict(stack.navigation_overrides), "mpc": dict(stack.mpc_overrides),
             "recorder": {"bag_directory": str(bag)}}
    listeners = 2 if record else 1  # the recorder and the supervisor hear the first step
    fixed["plant"].update({"clock_mode": clock_mode, "real_time_factor": float(real_time_factor)} if realtime else
                          {"lockstep_wait_for_subscribers": f"ship/ground_truth:{listeners}"})
    soft = {name: {"diagnostics_period_s": HEARTBEAT_PERIOD_S} for name in names}
    if not realtime:
        for name in {"mpc", "recorder"} & set(names):
            soft[name]["diagnostics_period_s"] = LOCKSTEP_STATUS_PERIOD_S
    source = str(params_file) if params_file else SOURCE
    merged: dict[str, dict] = {}
    configured: dict[str, dict] = {}  # before the wall-budget scaling
    for name in names:
        defaults = cached_defaults(name)
        check_known(given[name], defaults, f"{source}: node {fqns[name]}")
        for key in sorted(set(given[name]) & set(fixed[name])):
            raise ConfigError(source, f"{fqns[name]}.{key}", "set by the launch from the scenario and its "
                                                             "arguments; change it there")
        if given[name].get("use_sim_time") is False:
            raise ConfigError(source, f"{fqns[name]}.use_sim_time", "false is not possible (the plant's /clock)")
        values = {**defaults, **soft[name]}
        specs = section_specs(name)
        for key, value in given[name].items():
            values[key] = coerce(value, defaults[key], source, f"{fqns[name]}.{key}")
            problem = specs[key].problem(values[key]) if key in specs else None
            if problem:
                raise ConfigError(source, f"{fqns[name]}.{key}", problem)
        values.update(fixed[name])
        if name == "recorder":
            values["topics"] = namespaced_topics(str(values["topics"]), ns)
        configured[name] = values
        merged[name] = scaled_ages(name, values, real_time_factor) if realtime else values
    checked = replace(stack, plant=merged["plant"], navigation=merged["navigation"], mpc=merged["mpc"])
    # the periods and ages as configured, in simulated seconds (the wall-budget scaling comes after)
    check_step_periods(replace(stack, plant=configured["plant"], navigation=configured["navigation"],
                               mpc=configured["mpc"], guidance=configured.get("guidance", stack.guidance)))
    check_node_settings(checked)  # every node's settings as it will build them
    mission = stack.mission
    vessel = cached_vessel(mission.scenario.vessel)
    abort_hold_s = safety_settings(merged["guidance"], str(mission.scenario.source), mission.scenario).abort_hold_s
    step_s = float(merged["plant"]["step_period_s"])
    supervisor = {"scenario": str(stack.scenario_file), "map_sha256": mission.scenario.harbour.digest,
                  "time_limit_s": float(mission.time_limit_s),
                  "abort_hold_s": float(abort_hold_s), "length_m": float(vessel.length_m),
                  "beam_m": float(vessel.beam_m), "nodes": ",".join(names),
                  "step_wall_s": step_s / float(real_time_factor) if realtime else 0.0,
                  "run_info": str(run_dir / RUN_INFO) if record else "", "recorder": record}
    nodes = [LaunchNode(package, executable, name, merged[name]) for package, executable, name in GRAPH_NODES
             if name in merged]
    nodes.append(LaunchNode("ship_gnc_bringup", "mission_supervisor", SUPERVISOR, supervisor))
    return LaunchPlan(ns, tuple(nodes), run_dir)


def run_info(plan: LaunchPlan, scenario: str) -> dict:
    """What ``ship-gnc run`` writes beside its bag (``report.RUN_INFO``): the report's vessel and berth."""
    from ship_gnc_common.stack_config import resolve_scenario_file
    from ship_gnc_run.stack import cached_vessel
    from ship_guidance.scenario import load_scenario

    sc = load_scenario(resolve_scenario_file(scenario))
    vessel = cached_vessel(sc.vessel)
    return {"scenario": sc.name, "scenario_file": str(resolve_scenario_file(scenario)), "vessel": vessel.name,
            "length_m": vessel.length_m, "beam_m": vessel.beam_m,
            "thrust_max": [float(v) for v in vessel.thrusters.max_force], "berth": [float(v) for v in sc.berth],
            "outcome": "running", "launched_in": plan.namespace or "/"}


def write_plan(plan: LaunchPlan, scenario: str) -> LaunchPlan:
    """Write each node's parameter file into ``<run directory>/params`` (and the run
    information beside the bag); the plan with the files' paths."""
    folder = plan.run_directory / "params"
    folder.mkdir(parents=True, exist_ok=True)
    nodes = []
    for node in plan.nodes:
        path = folder / f"{node.name}.yaml"
        path.write_text(yaml.safe_dump(params_document(node.parameters), sort_keys=False))
        nodes.append(replace(node, params_file=str(path.resolve())))
    if plan.node(SUPERVISOR).parameters["recorder"]:
        (plan.run_directory / RUN_INFO).write_text(yaml.safe_dump(run_info(plan, scenario), sort_keys=False))
    return replace(plan, nodes=tuple(nodes))


def _bool(text: str) -> bool:
    value = text.strip().lower()
    if value in ("true", "1", "yes", "on"):
        return True
    if value in ("false", "0", "no", "off"):
        return False
    raise ConfigError(SOURCE, "argument", f"expected true or false, got {text!r}")


def main(argv: list[str] | None = None) -> int:
    """``launch_parameters``: write the launch's parameter files and print its processes as
    JSON, for a launch file that runs in another interpreter than this package's
    (ros2launch's); a bad input is one line on stderr and exit code 2."""
    import argparse
    import json
    import sys

    parser = argparse.ArgumentParser(prog="launch_parameters", description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("--clock-mode", default="lockstep", choices=CLOCK_MODES)
    parser.add_argument("--real-time-factor", type=float, default=1.0)
    parser.add_argument("--bag-directory", default="")
    parser.add_argument("--run-directory", default="")
    parser.add_argument("--namespace", default="")
    parser.add_argument("--params-file", default="")
    parser.add_argument("--use-sim-time", default="true")
    parser.add_argument("--no-record", action="store_true")
    args = parser.parse_args(argv)
    try:
        plan = launch_plan(args.scenario, args.clock_mode, args.real_time_factor, args.bag_directory or None,
                           not args.no_record, args.namespace, args.params_file or None, _bool(args.use_sim_time),
                           args.run_directory or None)
        plan = write_plan(plan, args.scenario)
    except (ConfigError, FileNotFoundError) as exc:
        print(f"{SOURCE}: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"{SOURCE}: cannot write the run directory: {exc}", file=sys.stderr)
        return 2
    print(json.dumps(plan.as_json()))
    return 0
