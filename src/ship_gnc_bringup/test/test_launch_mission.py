"""docking.launch.py's parameter generation and end-of-run rules, without ros2launch.

The real ``ros2 launch`` runs in ``make interop`` (interop/test_ros2_tools.py); here: the
generated per-node files (``/**`` keys) reach a node in a namespace (rcl itself parses them),
a user's key that matches no node and a parameter no node has are refused, the input age
limits scale with the real-time factor, and the launch's exit code follows the run's end.
"""

from __future__ import annotations

import importlib.util
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from gnc_testkit import REPO  # noqa: E402
from ship_gnc_bringup.launch_graph import (
    SUPERVISOR,
    key_matches,
    launch_plan,
    namespaced_topics,
    params_document,
    write_plan,
)
from ship_gnc_common.errors import ConfigError
from ship_gnc_run.outcome import EXIT_CODES

MISSION_END = REPO / "src" / "ship_gnc_bringup" / "launch" / "mission_end.py"
LAUNCH_PARAMETERS = Path(sys.prefix) / "lib" / "ship_gnc_bringup" / "launch_parameters"


def _mission_end():
    spec = importlib.util.spec_from_file_location("mission_end_under_test", MISSION_END)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _params_file(tmp_path: Path, doc: dict) -> Path:
    path = tmp_path / "user.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


def test_node_keys_match_as_rcl_matches_them():
    assert key_matches("plant", "/plant") and key_matches("/plant", "/plant")
    assert not key_matches("plant", "/ship1/plant")  # the namespaced launch's trap: 0 overrides applied
    assert key_matches("/**/plant", "/ship1/plant") and key_matches("/**/plant", "/plant")
    assert key_matches("/**", "/ship1/a/mpc") and key_matches("/ship1/*", "/ship1/mpc")
    assert not key_matches("/ship1/*", "/ship2/mpc") and not key_matches("/**/plant", "/ship1/planter")


def test_a_namespaced_launch_gives_each_node_the_users_parameters(tmp_path):
    user = _params_file(tmp_path, {"/**/guidance": {"ros__parameters": {"lookahead_m": 33.0}},
                                   "/ship1/mpc": {"ros__parameters": {"scaled": {"position_per_m": 2.0}}}})
    plan = write_plan(launch_plan("dogleg_channel", namespace="ship1", params_file=user,
                                  run_directory=tmp_path / "run"), "dogleg_channel")
    assert plan.namespace == "/ship1"
    assert [n.name for n in plan.nodes] == ["recorder", "plant", "guidance", "navigation", "mpc", SUPERVISOR]
    assert plan.node("guidance").parameters["lookahead_m"] == 33.0
    assert plan.node("mpc").parameters["scaled.position_per_m"] == 2.0
    assert plan.node("plant").parameters["lockstep_wait_for_subscribers"] == "ship/ground_truth:2"
    topics = plan.node("recorder").parameters["topics"].split(",")
    assert "/ship1/ship/ground_truth" in topics and "/clock" in topics and "/ship/ground_truth" not in topics
    doc = yaml.safe_load(Path(plan.node("guidance").params_file).read_text())
    assert list(doc) == ["/**"] and doc["/**"]["ros__parameters"]["lookahead_m"] == 33.0
    assert (tmp_path / "run" / "ship_gnc_run.yaml").is_file()
    assert json.loads(json.dumps(plan.as_json()))["nodes"][2]["params_file"] == plan.node("guidance").params_file


def test_rcl_applies_the_generated_file_to_a_node_in_a_namespace(tmp_path, leased_domain):
    """The generated ``/**`` file reaches /ship1/guidance; the stack file's ``guidance:`` key would not."""
    import rclpy

    values = {"lookahead_m": 33.0, "corridor": {"ahead_m": 410.0}}
    generated = tmp_path / "generated.yaml"
    generated.write_text(yaml.safe_dump(params_document({"lookahead_m": 33.0, "corridor.ahead_m": 410.0})))
    plain = tmp_path / "plain.yaml"
    plain.write_text(yaml.safe_dump({"guidance": {"ros__parameters": values}}))
    seen = {}
    for label, path in (("generated", generated), ("plain", plain)):
        context = rclpy.Context()
        rclpy.init(context=context, domain_id=leased_domain,
                   args=["--ros-args", "--params-file", str(path)])
        try:
            node = rclpy.create_node("guidance", namespace="ship1", context=context,
                                     automatically_declare_parameters_from_overrides=True,
                                     start_parameter_services=False, enable_rosout=False)
            seen[label] = {k: p.value for k, p in node.get_parameters_by_prefix("").items()
                           if k not in ("use_sim_time", "start_type_description_service")}
            node.destroy_node()
        finally:
            context.try_shutdown()
    assert seen["generated"] == {"lookahead_m": 33.0, "corridor.ahead_m": 410.0}
    assert seen["plain"] == {}  # why the launch generates its own files


def test_overrides_that_reach_no_node_are_refused(tmp_path):
    cases = [
        ({"plant": {"ros__parameters": {"seed": 3}}}, "ship1", "matches no node"),
        ({"/**/mpc": {"ros__parameters": {"no_such_gain": 1.0}}}, "", "unknown parameter"),
        ({"/**/plant": {"ros__parameters": {"vessel": "supply_vessel"}}}, "", "set by the launch"),
        ({"/**/guidance": {"ros__parameters": {"lookahead_m": -4.0}}}, "", "lookahead_m"),
        ({"/**/guidance": {"lookahead_m": 4.0}}, "", "ros__parameters"),
        ({"/**/recorder": {"ros__parameters": {"flush_period_s": 0.5}}}, "", None),  # fine with a recorder
    ]
    for doc, namespace, words in cases:
        user = _params_file(tmp_path, doc)
        if words is None:
            launch_plan("dogleg_channel", namespace=namespace, params_file=user, run_directory=tmp_path / "r")
            continue
        with pytest.raises(ConfigError, match=words) as raised:
            launch_plan("dogleg_channel", namespace=namespace, params_file=user, run_directory=tmp_path / "r")
        assert str(user) in str(raised.value), raised.value
    user = _params_file(tmp_path, {"/**/recorder": {"ros__parameters": {"flush_period_s": 0.5}}})
    with pytest.raises(ConfigError, match="matches no node"):  # no recorder when record:=false
        launch_plan("dogleg_channel", record=False, params_file=user, run_directory=tmp_path / "r")


def test_input_age_limits_scale_with_the_real_time_factor(tmp_path):
    lockstep = launch_plan("dogleg_channel", run_directory=tmp_path / "a")
    fast = launch_plan("dogleg_channel", "realtime", 50.0, run_directory=tmp_path / "b")
    slow = launch_plan("dogleg_channel", "realtime", 0.5, run_directory=tmp_path / "c")
    base_cmd = lockstep.node("plant").parameters["command_max_age_s"]
    base_state = lockstep.node("mpc").parameters["state_max_age_s"]
    assert fast.node("plant").parameters["command_max_age_s"] == pytest.approx(50.0 * base_cmd)
    assert fast.node("mpc").parameters["state_max_age_s"] == pytest.approx(50.0 * base_state)
    assert fast.node("plant").parameters["clock_mode"] == "realtime"
    assert fast.node("plant").parameters["real_time_factor"] == 50.0
    assert fast.node(SUPERVISOR).parameters["step_wall_s"] == pytest.approx(
        fast.node("plant").parameters["step_period_s"] / 50.0)
    assert slow.node("plant").parameters["command_max_age_s"] == base_cmd  # never tighter than configured
    assert "lockstep_wait_for_subscribers" not in {k for k, v in fast.node("plant").parameters.items()
                                                   if v == "ship/ground_truth:2"}


def test_bad_launch_arguments_are_refused_before_any_node_starts(tmp_path):
    for kwargs, words in (({"clock_mode": "sometimes"}, "clock_mode"), ({"namespace": "9ship"}, "namespace"),
                          ({"use_sim_time": False}, "use_sim_time"), ({"real_time_factor": 0.0}, "real_time_factor")):
        with pytest.raises(ConfigError, match=words):
            launch_plan("dogleg_channel", run_directory=tmp_path / "r", **kwargs)
    user = _params_file(tmp_path, {"/**/mpc": {"ros__parameters": {"no_such_gain": 1.0}}})
    done = subprocess.run([str(LAUNCH_PARAMETERS), "dogleg_channel", "--params-file", str(user),
                           "--run-directory", str(tmp_path / "r")], capture_output=True, text=True, timeout=120)
    assert done.returncode == 2 and "no_such_gain" in done.stderr and "Traceback" not in done.stderr
    assert len(done.stderr.strip().splitlines()) == 1 and not (tmp_path / "r").exists()


def test_namespaced_recorder_topics():
    assert namespaced_topics("/clock,/diagnostics,/ship/pose,/guidance/route,/tf", "/s1") == \
        "/clock,/diagnostics,/s1/ship/pose,/s1/guidance/route,/tf"
    assert namespaced_topics("/ship/pose", "") == "/ship/pose"


def test_the_launch_ends_with_the_runs_exit_code():
    end = _mission_end()
    assert {end.NAMES[c]: c for c in end.NAMES} == EXIT_CODES  # the same table as ship-gnc run
    for code in (0, 1, 4, 5, 7):
        ending = end.RunEnding()
        assert ending.process_exited(end.SUPERVISOR, code, shutting_down=False)
        assert ending.code == code
        assert not ending.process_exited("plant", 0, shutting_down=True)  # the stop that follows
        assert ending.code == code
    ending = end.RunEnding()
    assert ending.process_exited("mpc", -9, shutting_down=False) and ending.code == 3
    assert "'mpc' was killed by signal 9" in ending.summary()
    assert not ending.process_exited(end.SUPERVISOR, 1, shutting_down=True) and ending.code == 3
    ending = end.RunEnding()
    assert ending.process_exited("recorder", 6, shutting_down=False) and ending.code == 6
    ending = end.RunEnding()
    assert ending.process_exited("guidance", 0, shutting_down=True) and ending.code == 1  # Ctrl-C
    ending = end.RunEnding()  # a terminal's Ctrl-C: the recorder's clean exit before the launch's own SIGINT
    assert ending.process_exited("recorder", 0, shutting_down=False) and ending.code == 1
    assert "interrupted: 'recorder' was stopped" in ending.summary()
    ending = end.RunEnding()
    assert ending.process_exited("navigation", 1, shutting_down=False) and ending.code == 3  # an error exit
    ending = end.RunEnding()
    assert ending.process_exited(end.SUPERVISOR, -11, shutting_down=False) and ending.code == 3
    ending = end.RunEnding()
    assert ending.bad_input("docking.launch.py: ...") and ending.code == 2


@pytest.mark.parametrize(("code", "own", "expected"), [(4, 0, 4), (3, 1, 3), (0, 1, 1), (0, 0, 0), (None, 1, 1)])
def test_the_process_exits_with_the_runs_code_whatever_launch_returns(code, own, expected):
    script = (f"import importlib.util, sys\n"
              f"spec = importlib.util.spec_from_file_location('m', {str(MISSION_END)!r})\n"
              f"m = importlib.util.module_from_spec(spec); spec.loader.exec_module(m)\n"
              f"e = m.RunEnding(); e.exit_at_interpreter_end()\n"
              f"if {code!r} is not None: e.process_exited(m.SUPERVISOR, {code!r}, False)\n"
              f"print('bye', flush=True)\n"
              f"sys.exit({own})\n")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert done.returncode == expected and done.stdout == "bye\n", (done.returncode, done.stderr)
