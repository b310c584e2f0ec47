"""Run one docking mission with the five ship-gnc nodes under ``ros2 launch``; it ends with the run.

    ros2 launch ship_gnc_bringup docking.launch.py [scenario:=south_harbour] \
        [clock_mode:=lockstep|realtime] [real_time_factor:=1.0] [namespace:=NS] [use_sim_time:=true] \
        [params_file:=PATH] [run_directory:=DIR] [bag_directory:=DIR] [record:=true] [live:=PORT]

Lockstep by default: the plant steps as soon as every node answered (South Harbour in about a
minute).  ``mission_supervisor`` judges the run from ground truth; when the run ends (docked,
time limit, collision, aborted, or a node that stops answering) it exits and the launch stops
every node cleanly (the recorder finishes the bag).  The exit code of ``ros2 launch`` is the
run's, as ``ship-gnc run``'s: 0 docked, 1 time limit (or Ctrl-C), 2 bad input (nothing
started), 3 node failed (a node that exits or freezes), 4 collision, 5 aborted, 6 recorder
failed, 7 interference.

Parameters: each node gets one generated YAML keyed ``/**`` (in ``<run_directory>/params``),
computed by this package's ``launch_parameters`` executable from the installed
config/ship_gnc.yaml, the scenario and ``params_file``; it plans the route and checks every
file first, so a bad scenario, a key of ``params_file`` that matches no node (``plant:`` with
a namespace: write ``/**/plant:``) or an unknown parameter stops the launch before any node
starts.  Run as its own process, it works whatever Python ros2launch runs in.
"""

import importlib.util
import json
import os
import subprocess
from pathlib import Path

from ament_index_python.packages import get_package_prefix
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, LogInfo, OpaqueFunction
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = "ship_gnc_bringup"
# the stop: SIGINT, then SIGTERM (also a clean stop for these nodes), then SIGKILL.  Longer than
# launch's 5 s + 5 s: a loaded machine took more than 5 s for a clean stop after SIGINT
STOP_SIGTERM_AFTER_S = "20"
STOP_SIGKILL_AFTER_S = "10"
ARGUMENTS = {
    "scenario": ("south_harbour", "a scenario name in config/scenarios or a path to a scenario YAML"),
    "clock_mode": ("lockstep", "lockstep (as fast as the nodes answer, deterministic) or realtime (wall clock)"),
    "real_time_factor": ("1.0", "realtime: simulated seconds per wall second (input age limits scale with it)"),
    "namespace": ("", "namespace of every node and of the graph's relative topics (/clock, /diagnostics stay global)"),
    "use_sim_time": ("true", "every node on the plant's /clock (false is refused: the graph has no other time)"),
    "params_file": ("", "ROS parameter file applied over config/ship_gnc.yaml (keys must match nodes: /**/mpc)"),
    "run_directory": ("", "directory for the parameter files, run information and bag (default runs/launch_<time>)"),
    "bag_directory": ("", "bag directory to create (default <run_directory>/bag)"),
    "record": ("true", "record the run with the recorder node"),
    "live": ("", "serve the run over the Foxglove WebSocket protocol on this loopback port (live_view_node)"),
}


def _mission_end():
    """``mission_end.py`` beside this file (plain Python: loaded by path, whatever runs launch)."""
    path = os.path.join(os.path.dirname(os.path.realpath(__file__)), "mission_end.py")
    spec = importlib.util.spec_from_file_location("ship_gnc_mission_end", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _nodes(context):
    mission_end = _mission_end()
    ending = mission_end.RunEnding()
    ending.exit_at_interpreter_end()
    value = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    live = value["live"].strip()
    if live and not (live.isdigit() and 0 < int(live) < 65536):  # refused before anything starts
        ending.bad_input(f"live: expected a port number in 1..65535, got {live!r}")
        raise RuntimeError(f"docking.launch.py: key 'live': expected a port number in 1..65535, got {live!r}")
    port = int(live) if live else 0
    command = [os.path.join(get_package_prefix(PACKAGE), "lib", PACKAGE, "launch_parameters"), value["scenario"],
               "--clock-mode", value["clock_mode"], "--real-time-factor", value["real_time_factor"],
               "--namespace", value["namespace"], "--use-sim-time", value["use_sim_time"],
               "--params-file", value["params_file"], "--run-directory", value["run_directory"],
               "--bag-directory", value["bag_directory"]]
    if value["record"].strip().lower() not in ("true", "1", "yes"):
        command.append("--no-record")
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        ending.bad_input(done.stderr.strip() or f"{command[0]} failed with exit code {done.returncode}")
        raise RuntimeError(done.stderr.strip() or f"{command[0]} failed with exit code {done.returncode}")
    plan = json.loads(done.stdout)

    def on_exit(name):
        def handle(event, ctx):
            if ending.process_exited(name, event.returncode, ctx.is_shutdown):
                return [LogInfo(msg=ending.summary()), EmitEvent(event=Shutdown(reason=ending.summary()))]
            return None
        return handle

    actions = [LogInfo(msg=f"ship-gnc: run directory {plan['run_directory']}; namespace "
                           f"'{plan['namespace'] or '/'}'; parameters in {plan['run_directory']}/params")]
    for n in plan["nodes"]:
        actions.append(Node(package=n["package"], executable=n["executable"], name=n["name"],
                            namespace=plan["namespace"] or None, output="screen",
                            parameters=[Path(n["params_file"])], on_exit=on_exit(n["name"]),
                            sigterm_timeout=STOP_SIGTERM_AFTER_S, sigkill_timeout=STOP_SIGKILL_AFTER_S))
    if port:
        # the live view (ship_gnc_bringup live_view_node, docs/frames_and_live_view.md): not part of
        # the run's judgement; it stops with the launch
        actions.append(Node(package=PACKAGE, executable="live_view_node", name="live_view",
                            namespace=plan["namespace"] or None, output="screen",
                            parameters=[{"port": port, "host": "127.0.0.1"}],
                            sigterm_timeout=STOP_SIGTERM_AFTER_S, sigkill_timeout=STOP_SIGKILL_AFTER_S))
    return actions


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([*(DeclareLaunchArgument(name, default_value=default, description=text)
                                for name, (default, text) in ARGUMENTS.items()),
                              OpaqueFunction(function=_nodes)])
