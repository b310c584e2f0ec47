"""Dock a ship with the five ship-gnc nodes under ``ros2 launch``.

    ros2 launch ship_gnc_bringup docking.launch.py [scenario:=south_harbour] \
        [clock_mode:=realtime|lockstep] [real_time_factor:=1.0] [bag_directory:=DIR] \
        [record:=true] [params_file:=PATH]

Each node gets the stack parameter file and the parameters ``ship-gnc run`` gives it for
the scenario, computed by this package's ``launch_parameters`` executable (it plans the
route and checks every file first, so a bad scenario stops the launch before any node
starts; run as its own process, it works whatever Python ros2launch runs in).  The run
does not end by itself: watch ``/guidance/mission_state`` and stop with Ctrl-C; every node
then exits cleanly and the recorder finishes the bag (MCAP footer, metadata.yaml).  A node
that exits on its own (e.g. refusing a bad parameter) shuts the whole launch down.
"""

import json
import os
import subprocess

from ament_index_python.packages import get_package_prefix, get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = "ship_gnc_bringup"
ARGUMENTS = {
    "scenario": ("south_harbour", "a scenario name in config/scenarios or a path to a scenario YAML"),
    "clock_mode": ("realtime", "realtime (paced by the wall clock) or lockstep (as fast as possible)"),
    "real_time_factor": ("1.0", "realtime: simulated seconds per wall second"),
    "bag_directory": ("", "bag directory to create (default runs/launch_<time>/bag)"),
    "record": ("true", "record the run with the recorder node"),
    "params_file": ("", "stack parameter file (default: the installed config/ship_gnc.yaml)"),
}


def _nodes(context):
    value = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENTS}
    params_file = value["params_file"] or os.path.join(get_package_share_directory("ship_gnc_common"), "config",
                                                       "ship_gnc.yaml")
    command = [os.path.join(get_package_prefix(PACKAGE), "lib", PACKAGE, "launch_parameters"), value["scenario"],
               "--clock-mode", value["clock_mode"], "--real-time-factor", value["real_time_factor"],
               "--bag-directory", value["bag_directory"]]
    if value["record"].strip().lower() not in ("true", "1", "yes"):
        command.append("--no-record")
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(done.stderr.strip() or f"{command[0]} failed with exit code {done.returncode}")
    return [Node(package=n["package"], executable=n["executable"], name=n["name"], output="screen",
                 parameters=[params_file, n["overrides"]], on_exit=Shutdown(reason=f"node '{n['name']}' exited"))
            for n in json.loads(done.stdout)]


def generate_launch_description() -> LaunchDescription:
    return LaunchDescription([*(DeclareLaunchArgument(name, default_value=default, description=text)
                                for name, (default, text) in ARGUMENTS.items()),
                              OpaqueFunction(function=_nodes)])
