"""Declare a node's parameters from the stack file and read them once (rclpy adapter)."""

from __future__ import annotations

from rcl_interfaces.msg import ParameterDescriptor
from rclpy.node import Node
from rclpy.parameter import Parameter

from ship_gnc_common.stack_config import ParamValue, check_known, coerce, node_defaults


def declare_stack_parameters(node: Node, section: str) -> dict[str, ParamValue]:
    """Declare every parameter of ``section`` with its default from the stack file.

    Values given with ``--params-file`` or ``-p`` override the defaults.  Unknown names
    and values of the wrong type raise :class:`ConfigError` naming the parameter, so the
    node refuses to start instead of running with a typo ignored.
    """
    source = f"parameters of node '{node.get_fully_qualified_name()}'"
    defaults = node_defaults(section)
    # rclpy keeps the overrides from the command line and parameter files here; it has
    # no public accessor for them, and this attribute has been stable since Dashing.
    overrides = getattr(node, "_parameter_overrides", {})
    check_known(overrides, defaults, source)
    values: dict[str, ParamValue] = {}
    for name, default in defaults.items():
        if node.has_parameter(name):  # declared by rclpy itself (use_sim_time)
            if name not in overrides:
                node.set_parameters([Parameter(name, value=default)])
            values[name] = coerce(node.get_parameter(name).value, default, source, name)
            continue
        descriptor = ParameterDescriptor(dynamic_typing=True)
        value = node.declare_parameter(name, default, descriptor).value
        values[name] = coerce(value, default, source, name)
    return values


def wall_clock():
    """A steady clock for timers that must tick in wall time even under ``use_sim_time``
    (diagnostics, discovery, flushing): sim time stands still until the plant publishes
    /clock, and a recorder that waited for it would deadlock the lockstep start."""
    from rclpy.clock import Clock, ClockType

    return Clock(clock_type=ClockType.STEADY_TIME)
