"""What docking.launch.py starts (its parameter source, without ros2launch)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from ship_gnc_bringup.launch_graph import launch_nodes
from ship_gnc_common.errors import ConfigError
from ship_gnc_run.stack import stack_parameters

pytestmark = pytest.mark.graph  # node processes on a leased domain (not in `make test-pure`)

LAUNCH_PARAMETERS = Path(sys.prefix) / "lib" / "ship_gnc_bringup" / "launch_parameters"


def test_the_launch_starts_the_five_nodes_with_what_ship_gnc_run_gives_them(tmp_path):
    nodes = {n.name: n for n in launch_nodes("dogleg_channel", "lockstep", bag_directory=tmp_path / "bag")}
    assert list(nodes) == ["recorder", "plant", "guidance", "navigation", "mpc"]
    stack = stack_parameters("dogleg_channel")
    assert nodes["guidance"].overrides == stack.guidance_overrides
    assert nodes["navigation"].overrides == stack.navigation_overrides
    assert nodes["plant"].overrides == {**stack.plant_overrides, "lockstep_wait_for_subscribers": "ship/ground_truth:1"}
    assert nodes["recorder"].overrides == {"bag_directory": str(tmp_path / "bag")}
    realtime = {n.name: n for n in launch_nodes("dogleg_channel", "realtime", 20.0, record=False)}
    assert "recorder" not in realtime
    assert realtime["plant"].overrides["clock_mode"] == "realtime"
    assert realtime["plant"].overrides["real_time_factor"] == 20.0
    assert realtime["navigation"].overrides["reference.match"] == "latest"


def test_bad_launch_arguments_fail_before_any_node_starts(tmp_path):
    with pytest.raises(ConfigError, match="clock_mode"):
        launch_nodes("dogleg_channel", "sometimes")
    (tmp_path / "bag").mkdir()
    (tmp_path / "bag" / "x_0.mcap").write_bytes(b"")
    with pytest.raises(ConfigError, match="already there"):
        launch_nodes("dogleg_channel", bag_directory=tmp_path / "bag")
    done = subprocess.run([str(LAUNCH_PARAMETERS), "atlantis"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "atlantis" in done.stderr and "Traceback" not in done.stderr
    done = subprocess.run([str(LAUNCH_PARAMETERS), "dogleg_channel", "--no-record"], capture_output=True, text=True,
                          timeout=120)
    assert done.returncode == 0 and [n["name"] for n in json.loads(done.stdout)] == ["plant", "guidance",
                                                                                     "navigation", "mpc"]
