"""What ``docking.launch.py`` starts: the five nodes and their parameters (no launch, no rclpy).

The parameters are those ``ship-gnc run`` gives its node processes (one place builds them:
:func:`ship_gnc_sim.direct.stack_parameters`, which also plans the route and checks
every file, so a bad scenario fails before any node starts).  Unlike ``ship-gnc run`` the
launch has no harness probe: nothing ends the run at docked; Ctrl-C stops every node
cleanly and the recorder finishes the bag.
"""

from __future__ import annotations

import datetime
from dataclasses import dataclass
from pathlib import Path

from ship_gnc_common.errors import ConfigError

CLOCK_MODES = ("realtime", "lockstep")


@dataclass(frozen=True)
class LaunchNode:
    """One node of the launch: ``package``/``executable`` named ``name`` with ``overrides``
    on top of the stack parameter file."""

    package: str
    executable: str
    name: str
    overrides: dict


def default_bag_directory(now: datetime.datetime | None = None) -> Path:
    """``runs/launch_<time>/bag`` (relative to where ``ros2 launch`` runs)."""
    now = now or datetime.datetime.now()
    return Path("runs") / f"launch_{now:%Y%m%d_%H%M%S}" / "bag"


def launch_nodes(scenario: str, clock_mode: str = "realtime", real_time_factor: float = 1.0,
                 bag_directory: str | Path | None = None, record: bool = True) -> list[LaunchNode]:
    """The nodes of one docking run, the recorder first so the bag starts with the graph."""
    from ship_gnc_run.stack import stack_parameters

    if clock_mode not in CLOCK_MODES:
        raise ConfigError("docking.launch.py", "clock_mode", f"must be one of {list(CLOCK_MODES)}, got {clock_mode!r}")
    realtime = clock_mode == "realtime"
    stack = stack_parameters(scenario, realtime=realtime)
    plant = dict(stack.plant_overrides)
    if realtime:
        plant.update({"clock_mode": "realtime", "real_time_factor": float(real_time_factor)})
    else:  # the recorder listens before the first step
        plant["lockstep_wait_for_subscribers"] = "ship/ground_truth:1" if record else ""
    nodes = [LaunchNode("ship_plant", "plant_node", "plant", plant),
             LaunchNode("ship_guidance", "guidance_node", "guidance", dict(stack.guidance_overrides)),
             LaunchNode("ship_navigation", "navigation_node", "navigation", dict(stack.navigation_overrides)),
             LaunchNode("ship_mpc", "mpc_node", "mpc", dict(stack.mpc_overrides))]
    if record:
        bag = Path(bag_directory) if bag_directory else default_bag_directory()
        if bag.exists() and any(bag.iterdir()):
            raise ConfigError(str(bag), "bag_directory", "a bag is already there; choose another")
        nodes.insert(0, LaunchNode("ship_gnc_bag", "recorder_node", "recorder", {"bag_directory": str(bag)}))
    return nodes


def main(argv: list[str] | None = None) -> int:
    """``launch_parameters``: the launch's nodes as JSON on stdout, for a launch file that
    runs in another interpreter than this package's (ros2launch's); a bad input is one line
    on stderr and exit code 2."""
    import argparse
    import json
    import sys

    parser = argparse.ArgumentParser(prog="launch_parameters", description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("--clock-mode", default="realtime", choices=CLOCK_MODES)
    parser.add_argument("--real-time-factor", type=float, default=1.0)
    parser.add_argument("--bag-directory", default="")
    parser.add_argument("--no-record", action="store_true")
    args = parser.parse_args(argv)
    try:
        nodes = launch_nodes(args.scenario, args.clock_mode, args.real_time_factor, args.bag_directory or None,
                             not args.no_record)
    except (ConfigError, FileNotFoundError) as exc:
        print(f"docking.launch.py: {exc}", file=sys.stderr)
        return 2
    print(json.dumps([n.__dict__ for n in nodes]))
    return 0
