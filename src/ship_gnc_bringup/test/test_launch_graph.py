"""What docking.launch.py starts (its parameter source, without ros2launch)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from ship_gnc_bringup.launch_graph import HEARTBEAT_PERIOD_S, SUPERVISOR, launch_plan
from ship_gnc_common.errors import ConfigError
from ship_gnc_run.stack import cached_defaults, stack_parameters

pytestmark = pytest.mark.graph  # node processes on a leased domain (not in `make test-pure`)

LAUNCH_PARAMETERS = Path(sys.prefix) / "lib" / "ship_gnc_bringup" / "launch_parameters"


def test_the_launch_starts_the_five_nodes_with_what_ship_gnc_run_gives_them(tmp_path):
    plan = launch_plan("dogleg_channel", "lockstep", bag_directory=tmp_path / "bag")
    nodes = {n.name: n.parameters for n in plan.nodes}
    assert list(nodes) == ["recorder", "plant", "guidance", "navigation", "mpc", SUPERVISOR]
    stack = stack_parameters("dogleg_channel")
    for name, overrides in (("guidance", stack.guidance_overrides), ("navigation", stack.navigation_overrides),
                            ("mpc", stack.mpc_overrides), ("plant", stack.plant_overrides)):
        assert set(nodes[name]) == set(cached_defaults(name)), name  # every parameter, none unknown
        assert {k: nodes[name][k] for k in overrides} == overrides, name
    assert nodes["plant"]["lockstep_wait_for_subscribers"] == "ship/ground_truth:2"
    assert nodes["plant"]["diagnostics_period_s"] == HEARTBEAT_PERIOD_S
    assert nodes["recorder"]["bag_directory"] == str(tmp_path / "bag")
    assert nodes[SUPERVISOR]["time_limit_s"] == stack.mission.time_limit_s
    realtime = {n.name: n.parameters for n in launch_plan("dogleg_channel", "realtime", 20.0, record=False,
                                                          run_directory=tmp_path / "rt").nodes}
    assert "recorder" not in realtime and realtime[SUPERVISOR]["nodes"] == "plant,guidance,navigation,mpc"
    assert realtime["plant"]["clock_mode"] == "realtime"
    assert realtime["plant"]["real_time_factor"] == 20.0
    assert realtime["navigation"]["reference.match"] == "latest"


def test_bad_launch_arguments_fail_before_any_node_starts(tmp_path):
    with pytest.raises(ConfigError, match="clock_mode"):
        launch_plan("dogleg_channel", "sometimes")
    (tmp_path / "bag").mkdir()
    (tmp_path / "bag" / "x_0.mcap").write_bytes(b"")
    with pytest.raises(ConfigError, match="already there"):
        launch_plan("dogleg_channel", bag_directory=tmp_path / "bag")
    done = subprocess.run([str(LAUNCH_PARAMETERS), "atlantis"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "atlantis" in done.stderr and "Traceback" not in done.stderr
    done = subprocess.run([str(LAUNCH_PARAMETERS), "dogleg_channel", "--no-record", "--run-directory",
                           str(tmp_path / "run")], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    plan = json.loads(done.stdout)
    assert [n["name"] for n in plan["nodes"]] == ["plant", "guidance", "navigation", "mpc", SUPERVISOR]
    assert all(Path(n["params_file"]).is_file() for n in plan["nodes"])
