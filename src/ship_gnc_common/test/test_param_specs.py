"""The parameter spec table against config/ship_gnc.yaml, and the descriptors and live
parameters a node gets from it (in-process rclpy, no other process)."""

from __future__ import annotations

import math

import pytest
import rclpy
from hypothesis import given
from hypothesis import strategies as st
from rcl_interfaces.msg import ParameterType
from rclpy.node import Node
from rclpy.parameter import Parameter

from gnc_testkit import CONFIG
from ship_gnc_common.errors import ConfigError
from ship_gnc_common.param_specs import ROS_OWNED, SPECS, ParamSpec
from ship_gnc_common.ros_params import declare_live_parameters, declare_stack_parameters, given_overrides
from ship_gnc_common.stack_config import node_defaults

STACK = CONFIG / "ship_gnc.yaml"
ROS_TYPES = {"bool": ParameterType.PARAMETER_BOOL, "int": ParameterType.PARAMETER_INTEGER,
             "float": ParameterType.PARAMETER_DOUBLE, "str": ParameterType.PARAMETER_STRING,
             "float[]": ParameterType.PARAMETER_DOUBLE_ARRAY}


@pytest.mark.parametrize("section", sorted(SPECS))
def test_every_parameter_of_the_stack_file_has_a_spec_and_every_spec_a_parameter(section):
    defaults = node_defaults(section, STACK)
    names = set(defaults) - ROS_OWNED
    assert sorted(names - set(SPECS[section])) == [], "parameters without a spec"
    assert sorted(set(SPECS[section]) - names) == [], "specs without a parameter"
    for name, spec in SPECS[section].items():
        assert spec.problem(defaults[name]) is None, f"{section}.{name}: the default breaks its own spec"
        assert spec.text and spec.description().startswith(spec.text)


def test_the_stack_file_has_no_section_without_specs():
    import yaml

    assert set(yaml.safe_load(STACK.read_text())) == set(SPECS)


def test_live_parameters_are_the_ones_worth_changing_at_run_time():
    live = {(s, n) for s, specs in SPECS.items() for n, spec in specs.items() if spec.live}
    assert ("plant", "real_time_factor") in live and ("guidance", "lookahead_m") in live
    assert ("guidance", "tolerance.cv2_position_m") in live and ("mpc", "scaled.position_per_m") in live
    assert ("mpc", "sample_time_s") not in live and ("plant", "vessel") not in live
    assert {s for s, _ in live} <= {"plant", "guidance", "mpc"}  # the nodes that apply them


@given(value=st.floats(allow_nan=True, allow_infinity=True))
def test_a_positive_float_spec_refuses_exactly_what_it_should(value):
    spec = ParamSpec("float", "s", "a period", above=0.0, high=100.0)
    ok = math.isfinite(value) and 0.0 < value <= 100.0
    assert (spec.problem(value) is None) == ok


def test_specs_refuse_wrong_types_choices_and_elements():
    assert "string" in ParamSpec("str", "", "x").problem(3)
    assert "one of" in ParamSpec("str", "", "x", choices=("a", "b")).problem("c")
    assert "element 1" in ParamSpec("float[]", "m", "x", above=0.0).problem([1.0, -2.0])
    assert "integer" in ParamSpec("int", "", "x", 0, 3).problem(True)
    assert "bool" in ParamSpec("bool", "", "x").problem(1)


@pytest.fixture
def context(monkeypatch, leased_domain):
    # as a node process started with these arguments (rclpy.init reads sys.argv)
    monkeypatch.setattr("sys.argv", ["node", "--ros-args", "-p", "guidance:lookahead_m:=50",
                                     "-p", "guidance:use_sim_time:=false"])
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=leased_domain)
    yield ctx
    ctx.try_shutdown()


def _node(context, name: str) -> Node:
    return Node(name, context=context, start_parameter_services=False, enable_rosout=False)


@pytest.mark.graph
def test_descriptors_are_typed_with_units_ranges_and_read_only(context):
    node = _node(context, "plant")
    try:
        values = declare_stack_parameters(node, "plant")
        for name, spec in SPECS["plant"].items():
            d = node.describe_parameter(name)
            assert d.type == ROS_TYPES[spec.kind] and not d.dynamic_typing and d.read_only, name
            assert spec.unit in d.description
        rtf = node.describe_parameter("real_time_factor")
        assert rtf.floating_point_range[0].from_value == 0.0 and rtf.floating_point_range[0].to_value == 1e6
        assert node.describe_parameter("seed").integer_range[0].from_value == 0
        assert values["real_time_factor"] == 1.0 and node.get_parameter("use_sim_time").value is False
        result = node.set_parameters([Parameter("real_time_factor", value=5.0)])[0]
        assert not result.successful and "read-only" in result.reason  # the plant applies nothing live here
    finally:
        node.destroy_node()


@pytest.mark.graph
def test_overrides_are_found_without_private_attributes_and_checked(context):
    node = _node(context, "guidance")
    try:
        given = given_overrides(node)
        assert given == {"lookahead_m": 50, "use_sim_time": False}
        values, _ = declare_live_parameters(node, "guidance")
        assert values["lookahead_m"] == 50.0 and isinstance(values["lookahead_m"], float)  # an int given for a float
        assert node.get_parameter("use_sim_time").value is False  # given: not the stack's true
    finally:
        node.destroy_node()
    other = _node(context, "navigation")
    try:
        declare_stack_parameters(other, "navigation")
        assert other.get_parameter("use_sim_time").value is True  # not given: the stack's default
    finally:
        other.destroy_node()


@pytest.mark.graph
def test_bad_overrides_refuse_the_start_naming_the_parameter(leased_domain):
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=leased_domain, args=["--ros-args", "-p", "recorder:flush_period_s:=-1.0"])
    node = _node(ctx, "recorder")
    try:
        with pytest.raises(ConfigError, match="flush_period_s.*must be >= 0.01 s"):
            declare_stack_parameters(node, "recorder")
    finally:
        node.destroy_node()
        ctx.try_shutdown()


@pytest.mark.graph
def test_live_sets_are_checked_queued_and_taken_once(context):
    node = _node(context, "mpc")
    try:
        def no_zero_heading_weight(candidate):
            return "heading weight 0 leaves yaw unstabilised" if candidate["scaled.heading_per_deg"] == 0 else None

        values, live = declare_live_parameters(node, "mpc", no_zero_heading_weight)
        refused = {
            "sample_time_s": 5.0,  # read once: rclpy refuses a read-only parameter
            "scaled.position_per_m": -1.0,  # below the range
            "scaled.speed_per_mps": math.nan,  # non-finite
            "scaled.heading_per_deg": 0.0,  # the node's own check
        }
        for name, value in refused.items():
            result = node.set_parameters([Parameter(name, value=value)])[0]
            assert not result.successful and result.reason, name
        assert node.set_parameters([Parameter("scaled.position_per_m", value="abc")])[0].successful is False
        assert node.set_parameters([Parameter("thesis.q_terminal", value=[1.0, 2.0])])[0].successful is False
        assert live.take_changes() == {}
        result = node.set_parameters([Parameter("scaled.position_per_m", value=4.0)])[0]
        assert result.successful
        assert node.get_parameter("scaled.position_per_m").value == 4.0
        assert live.take_changes() == {"scaled.position_per_m": 4.0}
        assert live.take_changes() == {} and live.values["scaled.position_per_m"] == 4.0
        assert values["scaled.position_per_m"] == 1.0  # the start-up values are left as they were
    finally:
        node.destroy_node()
