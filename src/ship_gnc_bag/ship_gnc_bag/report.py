"""``ship-gnc report BAG``: what happened in a run, from the MCAP alone (no in-memory state).

Reads any bag with the ship-gnc topics (ours or a foreign one: missing topics make their
figures ``null``; a run recorded in a namespace, ``/ship1/ship/...``, is found there:
``namespaces.py``), computes the figures below, and draws thesis-style PNGs: the map with
the trajectory, hull outlines and waypoints (Fig. 4.8), states and references over time
(Fig. 4.10) and the thruster forces (Fig. 4.9).
"""

from __future__ import annotations

import math
import sys
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import LineString

from ship_gnc_bag.bag_read import BagScan, read_bag
from ship_gnc_bag.namespaces import choose_namespace, split_topic
from ship_gnc_common import frames
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.run_files import ROLES
from ship_gnc_common.safe_yaml import load_yaml_file
from ship_gnc_model.hull import hull_polygon

RUN_INFO = "ship_gnc_run.yaml"  # written beside the bag by ship-gnc run: vessel, berth and outcome
RUN_FILES_TOPIC = "/guidance/run_files"  # the run's scenario, map and vessel files (in every bag)


@dataclass
class Report:
    """The figures of one run (SI; headings in degrees)."""

    bag: str
    messages_read: int
    truncated: bool
    problem: str
    namespace: str = ""  # the run's topics' namespace ("" the root; "/ship1" from a launch's namespace:=ship1)
    docked: bool | None = None
    time_to_dock_s: float | None = None
    duration_s: float | None = None
    final_position_error_m: float | None = None
    final_heading_error_deg: float | None = None
    min_hull_clearance_m: float | None = None
    energy_j: float | None = None
    max_thrust: list[float] | None = None  # |X| N, |Y| N, |N| N*m
    saturated_share: list[float] | None = None
    max_slack: float | None = None
    waypoint_switches: int | None = None
    mpc_solve_time_median_ms: float | None = None  # the MPC's window of steps (else its 1 Hz samples)
    mpc_solve_time_p99_ms: float | None = None
    mpc_step_time_median_ms: float | None = None
    mpc_step_time_p99_ms: float | None = None
    rejected_messages: dict[str, int] | None = None
    # the MPC's exact-penalty record (ship_mpc.controller: hard problem first, soft only without a solution)
    mpc_soft_resolves: int | None = None  # steps answered by the soft problem
    mpc_hard_infeasible_steps: int | None = None  # ... because the hard one was proved infeasible
    mpc_hard_iteration_limit_steps: int | None = None  # ... because its solve hit the iteration limit
    mpc_slack_steps: dict[str, int] | None = None  # steps with a slack above tolerance, per soft group


def _yaw(q) -> float:
    return frames.quaternion_xyzw_to_yaw(q.x, q.y, q.z, q.w)


def _stamp(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def _docked_in_truth(info: dict, berth, t: np.ndarray, xy: np.ndarray, yaw: np.ndarray, since_s: float) -> bool:
    """Whether some ground truth at or after the docked state's stamp lies within the berth's
    docking tolerance (``ship_gnc_run.outcome.BerthCheck``: the run's berth, guidance's docked.* values)."""
    from ship_gnc_common.stack_config import node_defaults
    from ship_gnc_run.outcome import BerthCheck

    pose = info.get("berth") or berth
    if pose is None or len(pose) != 3:
        return False
    defaults = node_defaults("guidance")
    check = BerthCheck(float(pose[0]), float(pose[1]), float(pose[2]),
                       float(info.get("docked_position_m", defaults["docked.position_m"])),
                       math.radians(float(info.get("docked_heading_deg", defaults["docked.heading_deg"]))))
    return any(check.within(float(x), float(y), float(a)) for tt, (x, y), a in zip(t, xy, yaw) if tt >= since_s - 1e-9)


# the graph's relative topics the report reads (under the run's namespace) and its global ones
RELATIVE_TOPICS = ("ship/ground_truth", "ship/thrust", "ship/thrust_cmd", "guidance/route", "guidance/markers",
                   "guidance/mission_state", "guidance/docked", "guidance/reference", RUN_FILES_TOPIC.lstrip("/"))
GLOBAL_TOPICS = ("/diagnostics",)


def collect(bag: str | Path, namespace: str | None = None) -> tuple[BagScan, dict[str, list], str]:
    """All messages of the topics the report uses, by topic as the root namespace names them
    (``/ship/ground_truth``, ...), in order, from the run's namespace (``namespaces``: the
    one the bag holds, or ``namespace``); and that namespace (``""``: the root)."""
    scan = BagScan(Path(bag))
    found: dict[str, list] = {}
    def wanted(topic: str) -> bool:
        return topic in GLOBAL_TOPICS or split_topic(topic, RELATIVE_TOPICS) is not None

    # one pass: every namespace's candidates are kept until the bag's topics are all known
    for topic, log_time, msg in read_bag(bag, scan, wanted):
        found.setdefault(topic, []).append((log_time, msg))
    ns = choose_namespace(scan.topics, namespace, scan.path)
    out = {f"/{name}": found.get(f"{ns}/{name}", []) for name in RELATIVE_TOPICS}
    out.update({name: found.get(name, []) for name in GLOBAL_TOPICS})
    return scan, out, ns


def build_report(bag: str | Path, run_info: dict | None = None,
                 namespace: str | None = None) -> tuple[Report, dict]:
    """The report and the series the figures need (of the run in ``namespace``, by default
    the one namespace the bag holds a run in: :func:`collect`)."""
    scan, data, ns = collect(bag, namespace)
    rep = Report(bag=str(bag), messages_read=scan.messages, truncated=scan.truncated, problem=scan.problem,
                 namespace=ns)
    # what the bag itself holds about its run (any recorder's bag) wins; the file beside it
    # (ship-gnc run's) adds only what the bag cannot say (the outcome, the scenario's path), and
    # where it names a run-file value the bag's differs from, that is said (the bag's is used)
    files = bag_run_files(data[RUN_FILES_TOPIC], scan.attachments)
    in_bag = bag_run_info(data[RUN_FILES_TOPIC], scan.attachments)
    bag_scenario, refused = _bag_scenario(files)
    if bag_scenario is not None:
        in_bag.update(scenario_facts(bag_scenario))
    side = run_info if run_info is not None else _run_info(bag)
    differs = side_file_differences(in_bag, side)
    if differs:
        print(f"report: the run information beside the bag differs from the run's files in the bag on "
              f"{'; '.join(differs)}: the bag's are used", file=sys.stderr)
    info = {**side, **in_bag}
    if not info.get("length_m") or not info.get("beam_m"):
        info = {k: v for k, v in info.items() if k not in ("length_m", "beam_m")}
    truth = [m for _, m in data["/ship/ground_truth"]]
    series: dict = {"truth": truth, "info": info}
    if truth:
        t = np.array([_stamp(m) for m in truth])
        xy = np.array([(m.pose.pose.position.x, m.pose.pose.position.y) for m in truth])
        yaw = np.array([_yaw(m.pose.pose.orientation) for m in truth])
        vel = np.array([(m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.angular.z) for m in truth])
        series.update(t=t, xy=xy, yaw=yaw, vel=vel)
        rep.duration_s = float(t[-1] - t[0])
    route = data["/guidance/route"]
    berth = None
    if route:
        p = route[-1][1].poses[-1].pose
        berth = (p.position.x, p.position.y, _yaw(p.orientation))
        series["waypoints"] = [(q.pose.position.x, q.pose.position.y) for q in route[-1][1].poses]
    if berth is not None and truth:
        rep.final_position_error_m = float(math.hypot(*(xy[-1] - berth[:2])))
        rep.final_heading_error_deg = float(abs(math.degrees(frames.wrap_angle(yaw[-1] - berth[2]))))
    mission = [(m.header.stamp, m.status[0].message) for _, m in data["/guidance/mission_state"] if m.status]
    docked = data["/guidance/docked"]  # bags written before guidance/mission_state existed
    if mission:
        rep.docked = mission[-1][1] == "docked"
        first = next((stamp for stamp, state in mission if state == "docked"), None)
        # the sim time at which the docked criterion was met (the state's own stamp)
        rep.time_to_dock_s = None if first is None else first.sec + 1e-9 * first.nanosec
    elif docked:
        rep.docked = bool(docked[-1][1].data)
        first = next((lt for lt, m in docked if m.data), None)
        rep.time_to_dock_s = None if first is None else first / 1e9
    if rep.docked and truth and rep.time_to_dock_s is not None and not _docked_in_truth(
            info, berth, series["t"], series["xy"], series["yaw"], rep.time_to_dock_s):
        # guidance's state is a claim on a topic any process can publish: the ground truth decides
        rep.docked, rep.time_to_dock_s = False, None
    boundaries = []
    for _, markers in data["/guidance/markers"][-1:]:
        for marker in markers.markers:
            if marker.ns in ("land", "quay") and len(marker.points) >= 2:
                boundaries.append(LineString([(p.x, p.y) for p in marker.points]))
    series["boundaries"] = boundaries
    harbour = _harbour(info, bag_scenario, refused)
    if refused is not None:  # the run's own map refused by the checked loader: no other land stands in for it
        print(f"report: {refused}; no hull clearance", file=sys.stderr)
        boundaries = []
    if (harbour is not None or boundaries) and truth and info.get("length_m") and info.get("beam_m"):
        hulls = np.array([hull_polygon(x, y, a, info["length_m"], info["beam_m"]) for (x, y), a in zip(xy, yaw)],
                         dtype=object)
        if harbour is not None:  # the run's own map object, as the planner and the judge had it
            from ship_guidance.hull_sweep import ObstacleIndex

            rep.min_hull_clearance_m = float(ObstacleIndex(harbour).distances(hulls).min())
        else:  # an old bag without its run's files or scenario: the land and quay markers guidance published
            rep.min_hull_clearance_m = float(min(shapely.distance(hulls, shapely.union_all(boundaries))))
        if rep.min_hull_clearance_m <= 0.0:
            rep.docked = False  # docked means docked with no contact on the way
    if str(info.get("outcome", "")).startswith("collision"):
        rep.docked = False
    elif info.get("outcome") not in (None, "running", "docked"):
        # the run ended otherwise (e.g. on its time limit) before the graph, still stepping while
        # it was stopped, docked: the bag's docked state comes after the end
        rep.docked = False
    thrust = [m for _, m in data["/ship/thrust"]]
    if thrust and truth:
        by_stamp = {_stamp(m): (m.wrench.force.x, m.wrench.force.y, m.wrench.torque.z) for m in thrust}
        tau = np.array([by_stamp.get(s, (0.0, 0.0, 0.0)) for s in t])
        power = np.abs(np.sum(tau * vel, axis=1))
        rep.energy_j = float(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(t))) if len(t) > 1 else 0.0
        series["tau"] = tau
    cmds = [m for _, m in data["/ship/thrust_cmd"]]
    if cmds:
        cmd = np.array([(m.wrench.force.x, m.wrench.force.y, m.wrench.torque.z) for m in cmds])
        series["cmd"], series["cmd_t"] = cmd, np.array([_stamp(m) for m in cmds])
        rep.max_thrust = [float(v) for v in np.max(np.abs(cmd), axis=0)]
        bounds = info.get("thrust_max")
        if bounds:
            rep.saturated_share = [float(v) for v in np.mean(np.abs(cmd) >= 0.999 * np.array(bounds), axis=0)]
    refs = data["/guidance/reference"]
    if refs:
        series["ref_t"] = np.array([_stamp(m) for _, m in refs])
        series["ref"] = np.array([(m.pose.position.x, m.pose.position.y, _yaw(m.pose.orientation)) for _, m in refs])
    _diagnostics(rep, [m for _, m in data["/diagnostics"]])
    return rep, series


def _number(value: object) -> float | None:
    """A diagnostics value as a finite float, or None (a foreign or damaged bag's text)."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        return None
    return number if math.isfinite(number) else None


def _diagnostics(rep: Report, arrays: list) -> None:
    last: dict[str, dict[str, str]] = {}
    slack, solve = [], []
    for array in arrays:
        for status in array.status:
            values = {kv.key: kv.value for kv in status.values}
            last[status.name.split(":")[0]] = values
            if _number(values.get("slack")) is not None:
                slack.append(_number(values["slack"]))
            if status.name.startswith("mpc") and _number(values.get("solve_time_ms")) is not None:
                solve.append(_number(values["solve_time_ms"]))
    if slack:
        rep.max_slack = max(slack)
    if solve:
        rep.mpc_solve_time_median_ms = float(np.median(solve))
        rep.mpc_solve_time_p99_ms = float(np.percentile(solve, 99))
    switches = _number(last.get("guidance", {}).get("switches"))
    if switches is not None:
        rep.waypoint_switches = int(switches)
    mpc = last.get("mpc", {})
    # the MPC's own statistics over its last steps (every step, not the 1 Hz samples above)
    median, p99 = _number(mpc.get("solve_time_median_ms")), _number(mpc.get("solve_time_p99_ms"))
    if median is not None and p99 is not None:
        rep.mpc_solve_time_median_ms, rep.mpc_solve_time_p99_ms = median, p99
    slack_max = _number(mpc.get("slack_max"))
    if slack_max is not None:
        rep.max_slack = max(rep.max_slack or 0.0, slack_max)
    for name in ("soft_resolves", "hard_infeasible_steps", "hard_iteration_limit_steps"):
        count = _number(mpc.get(name))
        if count is not None:
            setattr(rep, f"mpc_{name}", int(count))
    if rep.mpc_soft_resolves is not None:  # a bag of this version: every group's count, zero too
        rep.mpc_slack_steps = {k[len("slack_steps_"):]: int(_number(v) or 0) for k, v in sorted(mpc.items())
                               if k.startswith("slack_steps_")}
    median, p99 = _number(mpc.get("step_time_median_ms")), _number(mpc.get("step_time_p99_ms"))
    if median is not None and p99 is not None:
        rep.mpc_step_time_median_ms, rep.mpc_step_time_p99_ms = median, p99
    rejected = {}
    for node, values in last.items():
        for key in ("rejected", "commands_rejected"):
            count = _number(values.get(key))
            if count is not None:
                rejected[node] = int(count)
    rep.rejected_messages = rejected or None


def bag_run_info(messages: list, attachments: dict[str, bytes]) -> dict:
    """Scenario name, vessel, its size and thrust limits from the run's files in the bag: the
    ``guidance/run_files`` message (any recorder), else the recorder's attachments.  A damaged
    text gives ``{}`` (the bag is still reported, without what the files add)."""
    from ship_gnc_common.run_files import RunFile, parse_run_files
    from ship_gnc_common.safe_yaml import load_yaml_text
    from ship_gnc_model.vessel import vessel_from_dict

    try:
        if messages:
            files = parse_run_files(messages[-1][1].data, RUN_FILES_TOPIC)
        else:
            files = [RunFile(name.split("/", 1)[0], name.split("/", 1)[1], data.decode())
                     for name, data in attachments.items()
                     if name.split("/", 1)[0] in ("scenario", "vessel") and "/" in name]
        by_role = {f.role: f for f in files}
        info: dict = {}
        if "scenario" in by_role:
            doc = load_yaml_text(by_role["scenario"].text, f"bag: scenario/{by_role['scenario'].name}")
            if isinstance(doc, dict) and isinstance(doc.get("scenario"), dict):
                info["scenario"] = str(doc["scenario"].get("name", ""))
        if "vessel" in by_role:
            source = f"bag: vessel/{by_role['vessel'].name}"
            doc = load_yaml_text(by_role["vessel"].text, source)
            if not isinstance(doc, dict) or "vessel" not in doc:
                raise ConfigError(source, "", "expected one top-level key 'vessel'")
            vessel = vessel_from_dict(doc["vessel"], source)
            info.update(vessel=vessel.name, length_m=float(vessel.length_m), beam_m=float(vessel.beam_m),
                        thrust_max=[float(v) for v in vessel.thrusters.max_force])
        return _checked_info(info)
    except (ConfigError, UnicodeDecodeError, ValueError):
        return {}


def _run_info(bag: str | Path) -> dict:
    """``ship_gnc_run.yaml`` beside the bag, keeping only values of the types the report uses
    (a damaged or hand-edited file must not break the report of a good bag)."""
    path = Path(bag)
    for candidate in (path / RUN_INFO, path.parent / RUN_INFO):
        if candidate.is_file():
            try:
                info = load_yaml_file(candidate)
            except ConfigError:  # damaged: the bag is still reported, without what the file adds
                return {}
            return _checked_info(info) if isinstance(info, dict) else {}
    return {}


def bag_run_files(messages: list, attachments: dict[str, bytes]) -> list:
    """The run's files as the bag carries them: the last ``guidance/run_files`` message, else the
    recorder's attachments; [] when there are none or the text is damaged."""
    from ship_gnc_common.run_files import RunFile, parse_run_files

    try:
        if messages:
            return parse_run_files(messages[-1][1].data, RUN_FILES_TOPIC)
        return [RunFile(name.split("/", 1)[0], name.split("/", 1)[1], data.decode())
                for name, data in attachments.items() if "/" in name and name.split("/", 1)[0] in ROLES]
    except (ConfigError, UnicodeDecodeError, ValueError):
        return []


def _bag_scenario(files: list) -> tuple[object | None, str | None]:
    """(the run's scenario, None) through the one checked loader the planner, guidance and the
    judge use (``ship_guidance.scenario``), from the scenario, map and vessel the bag carries
    (the text the run's guidance loaded); (None, why) when that loader refuses them; (None,
    None) when the bag carries no scenario and map."""
    from ship_guidance.scenario import load_run_files_scenario

    if not {"scenario", "map"} <= {f.role for f in files}:
        return None, None
    try:
        return load_run_files_scenario(files), None
    except ConfigError as exc:
        return None, f"the run's map in the bag is refused: {exc}"


def _run_map(info: dict, files: list) -> tuple[object | None, str | None]:
    """(the run's map, None) from the bag's files (:func:`_bag_scenario`), else from the run
    information's scenario file; (None, why) when the bag's map is refused; (None, None) when
    there is neither."""
    scenario, refused = _bag_scenario(files)
    return _harbour(info, scenario, refused), refused


def _harbour(info: dict, bag_scenario: object | None, refused: str | None) -> object | None:
    """The run's map: the bag's scenario's, none when the bag's was refused, else the run
    information's scenario file's (an old bag without its run's files)."""
    if bag_scenario is not None:
        return bag_scenario.harbour
    return None if refused is not None else _scenario_file_map(info)


def _scenario_file_map(info: dict) -> object | None:
    """An old bag without its run's files: the map of the run information's scenario file."""
    from ship_guidance.scenario import load_scenario

    path = info.get("scenario_file")
    if not isinstance(path, str) or not Path(path).is_file():
        return None
    try:
        return load_scenario(path).harbour
    except (ConfigError, OSError):
        return None


def scenario_facts(scenario) -> dict:
    """The run-information values a scenario decides: its name, berth (ENU, ROS yaw) and the
    docked tolerances guidance judged with (the scenario's guidance overrides, else the defaults)."""
    from ship_gnc_common.stack_config import node_defaults

    guidance = {**node_defaults("guidance"), **scenario.guidance_overrides}
    return {"scenario": scenario.name, "berth": [float(v) for v in scenario.berth],
            "docked_position_m": float(guidance["docked.position_m"]),
            "docked_heading_deg": float(guidance["docked.heading_deg"])}


# the run-information keys the run's files decide (the bag's win over the file beside it)
RUN_FILE_KEYS = ("scenario", "vessel", "length_m", "beam_m", "thrust_max", "berth", "docked_position_m",
                 "docked_heading_deg")


def side_file_differences(in_bag: dict, side: dict) -> list[str]:
    """``key (beside: value, bag: value)`` for each run-file value both name differently."""
    def same(a: object, b: object) -> bool:
        if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
            return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
        if _number(a) is not None and _number(b) is not None and not isinstance(a, bool):
            return math.isclose(float(a), float(b), rel_tol=1e-9, abs_tol=1e-9)
        return a == b

    return [f"{key} (beside: {side[key]!r}, bag: {in_bag[key]!r})" for key in RUN_FILE_KEYS
            if key in side and key in in_bag and not same(side[key], in_bag[key])]


def _checked_info(info: dict) -> dict:
    def positive(value: object) -> bool:
        return _number(value) is not None and not isinstance(value, bool) and float(value) > 0.0

    numbers = ("length_m", "beam_m", "thrust_max", "berth", "docked_position_m", "docked_heading_deg")
    out = {k: v for k, v in info.items() if k not in numbers}
    for key in ("length_m", "beam_m", "docked_position_m", "docked_heading_deg"):
        if positive(info.get(key)):
            out[key] = float(info[key])
    berth = info.get("berth")
    if isinstance(berth, list) and len(berth) == 3 and all(_number(v) is not None and not isinstance(v, bool)
                                                           for v in berth):
        out["berth"] = [float(v) for v in berth]
    bounds = info.get("thrust_max")
    if isinstance(bounds, list) and len(bounds) == 3 and all(positive(b) for b in bounds):
        out["thrust_max"] = [float(b) for b in bounds]
    return out


def format_report(rep: Report) -> str:
    """Human-readable lines."""
    head = f"bag {rep.bag}: {rep.messages_read} messages read"
    if rep.namespace:
        head += f", the run in namespace {rep.namespace}"
    if rep.truncated:
        head += f" (TRUNCATED or DAMAGED: only what was readable is reported: {rep.problem})"
    lines = [head]
    fields = {name: value for name, value in asdict(rep).items()
              if name not in ("bag", "messages_read", "truncated", "problem", "namespace")}
    width = max(map(len, fields))
    for name, value in fields.items():
        text = "not in this bag" if value is None else (f"{value:.3f}" if isinstance(value, float) else str(value))
        lines.append(f"  {name:{width}}: {text}")
    return "\n".join(lines)


def write_figures(rep: Report, series: dict, out: Path, hull_every_s: float = 120.0) -> list[Path]:
    """Fig. 4.8/4.9/4.10-style PNGs; returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    written = []
    if "xy" in series:
        fig, ax = plt.subplots(figsize=(8, 8))
        for line in series.get("boundaries", []):
            ax.plot(*line.xy, color="saddlebrown", lw=1.0)
        ax.plot(series["xy"][:, 0], series["xy"][:, 1], "r-", lw=1.2, label="centre of gravity")
        info = series["info"]
        if info.get("length_m"):
            last = -math.inf
            for (x, y), a, t in zip(series["xy"], series["yaw"], series["t"]):
                if t - last >= hull_every_s:
                    ax.plot(*hull_polygon(x, y, a, info["length_m"], info["beam_m"]).exterior.xy, "g-", lw=0.6)
                    last = t
        if series.get("waypoints"):
            wps = np.array(series["waypoints"])
            ax.plot(wps[:, 0], wps[:, 1], "b^", label="waypoints")
        ax.set_aspect("equal")
        ax.set_xlabel("east (m)")
        ax.set_ylabel("north (m)")
        ax.legend()
        ax.set_title("Trajectory and hull outlines (cf. thesis Fig. 4.8)")
        written.append(_save(plt, fig, out / "trajectory.png"))
        fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
        for i, (name, unit) in enumerate((("east", "m"), ("north", "m"), ("yaw", "deg"))):
            y = series["xy"][:, i] if i < 2 else np.degrees(series["yaw"])
            axes[i].plot(series["t"], y, "b-", label="state")
            if "ref" in series:
                r = series["ref"][:, i] if i < 2 else np.degrees(series["ref"][:, 2])
                axes[i].plot(series["ref_t"], r, "r--", label="reference")
            axes[i].set_ylabel(f"{name} ({unit})")
            axes[i].grid(True)
        written.append(_save_time_panels(plt, fig, axes, "States and references (cf. thesis Fig. 4.10)",
                                         out / "states.png"))
    if "cmd" in series:
        fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
        for i, name in enumerate(("surge force X (N)", "sway force Y (N)", "yaw moment N (N m)")):
            axes[i].plot(series["cmd_t"], series["cmd"][:, i], "b-", label="command")
            if "tau" in series:
                axes[i].plot(series["t"], series["tau"][:, i], "g-", label="actual")
            axes[i].set_ylabel(name)
            axes[i].grid(True)
        written.append(_save_time_panels(plt, fig, axes, "Thruster forces, FLU (cf. thesis Fig. 4.9)",
                                         out / "thrust.png"))
    return written


def _save_time_panels(plt, fig, axes, title: str, path: Path) -> Path:
    """Finish a stack of panels over time (legend on top, time axis below) and save it."""
    axes[0].legend()
    axes[-1].set_xlabel("time (s)")
    fig.suptitle(title)
    return _save(plt, fig, path)


def _save(plt, fig, path: Path) -> Path:
    """Write ``fig`` as PNG and free it."""
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
