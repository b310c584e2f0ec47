"""Declare a node's parameters from the stack file with typed descriptors (rclpy adapter).

Every parameter of a section of ``config/ship_gnc.yaml`` is declared with the type of its
default (no dynamic typing) and a descriptor built from its spec in ``param_specs``: unit
and meaning in the description, ``FloatingPointRange``/``IntegerRange`` for scalars with a
range, the accepted values in ``additional_constraints``.  Values given with
``--params-file``/``-p`` are checked against the spec before any node runs (one line naming
the parameter; unknown names are refused too).  Parameters read once are ``read_only``, so
``ros2 param set`` on them fails with rclpy's reason.

Live parameters (the spec says which) are writable only when the node asks for them with
:func:`declare_live_parameters`: a set-parameters callback checks each value (type, range,
finiteness, length, then the node's own ``validate`` on the whole candidate set) and
refuses it with the reason, or accepts it and queues it; the node calls
:meth:`LiveParameters.take_changes` once per step and applies what it gets.
"""

from __future__ import annotations

import sys
import threading
from collections.abc import Callable, Mapping

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter

from ship_gnc_common.errors import ConfigError
from ship_gnc_common.param_specs import ROS_OWNED, ParamSpec, section_specs
from ship_gnc_common.stack_config import ParamValue, check_known, coerce, node_defaults

Validator = Callable[[dict[str, ParamValue]], str | None]
FLOAT_MAX = sys.float_info.max


def declare_stack_parameters(node: Node, section: str) -> dict[str, ParamValue]:
    """Declare every parameter of ``section``, all read once (``read_only``); the values."""
    return _declare(node, section, live=False)


def declare_live_parameters(node: Node, section: str,
                            validate: Validator | None = None) -> tuple[dict[str, ParamValue], LiveParameters]:
    """Declare ``section`` with its live parameters writable; the values and the queue of
    accepted changes the node applies at its next step."""
    values = _declare(node, section, live=True)
    return values, LiveParameters(node, section, values, validate)


def descriptor(name: str, spec: ParamSpec, read_only: bool) -> ParameterDescriptor:
    """The typed descriptor ``ros2 param describe`` shows for ``spec``."""
    d = ParameterDescriptor(name=name, description=spec.description(), additional_constraints=spec.range_text(),
                            read_only=read_only, dynamic_typing=False)
    low = spec.low if spec.low is not None else spec.above
    if spec.kind == "float" and (low is not None or spec.high is not None):
        d.floating_point_range = [FloatingPointRange(
            from_value=float(low) if low is not None else -FLOAT_MAX,
            to_value=float(spec.high) if spec.high is not None else FLOAT_MAX, step=0.0)]
    elif spec.kind == "int" and (low is not None or spec.high is not None):
        d.integer_range = [IntegerRange(from_value=int(low) if low is not None else -(2**63),
                                        to_value=int(spec.high) if spec.high is not None else 2**63 - 1, step=1)]
    return d


def _spec_for(name: str, default: ParamValue, specs: Mapping[str, ParamSpec]) -> ParamSpec:
    """The spec of ``name``; a parameter the table does not know yet (a test keeps the table
    complete) gets a plain typed, read-only one from its default."""
    if name in specs:
        return specs[name]
    kind = {bool: "bool", int: "int", float: "float", str: "str"}.get(type(default), "float[]")
    return ParamSpec(kind, "", "(no spec in ship_gnc_common/param_specs.py yet)")


def _declare(node: Node, section: str, live: bool) -> dict[str, ParamValue]:
    source = f"parameters of node '{node.get_fully_qualified_name()}'"
    defaults = node_defaults(section)
    specs = section_specs(section)
    overrides = given_overrides(node)
    check_known(overrides, defaults, source)
    values: dict[str, ParamValue] = {}
    for name, default in defaults.items():
        if name in ROS_OWNED:  # declared by rclpy itself (use_sim_time): the stack's default unless given
            if name not in overrides:
                node.set_parameters([Parameter(name, value=default)])
            values[name] = coerce(node.get_parameter(name).value, default, source, name)
            continue
        spec = _spec_for(name, default, specs)
        value = coerce(overrides.get(name, default), default, source, name)
        problem = spec.problem(value)
        if problem:
            raise ConfigError(source, name, problem)
        node.declare_parameter(name, value, descriptor(name, spec, read_only=not (live and spec.live)),
                               ignore_override=True)
        values[name] = value
    node.add_on_set_parameters_callback(refuse_ros_owned)
    return values


def refuse_ros_owned(parameters: list[Parameter]) -> SetParametersResult:
    """A set of a parameter rclpy declares itself (``use_sim_time``) is refused on every node:
    it is read once at start-up, and a node switched to wall time mid-run stamped 246
    messages 57 years after sim time 0 (issue 18)."""
    for p in parameters:
        if p.name in ROS_OWNED:
            return SetParametersResult(successful=False, reason=f"{p.name} is read once at start-up (the node's "
                                                                "clock cannot change under it); restart the node")
    return SetParametersResult(successful=True)


def given_overrides(node: Node) -> dict[str, ParamValue]:
    """The values given to ``node`` with ``--params-file``/``-p`` (its name and namespace
    matched as rcl matches them), read through rclpy's public API: a short-lived node of
    the same name in the same context declares every override automatically.

    rclpy declares some parameters on every node, given or not (seen on a node with no
    arguments); of those only ``use_sim_time`` is the stack's, and whether it was given is
    told by two more such nodes that read the process's arguments after a ``true`` and a
    ``false`` of their own (a later value wins): they agree only when the arguments set it.
    """
    rclpy_own = set(_probe_parameters(node, []))  # what rclpy declares on every node (use_sim_time, ...)
    values = {name: p.value for name, p in _probe_parameters(node).items() if name not in rclpy_own}
    with_true, with_false = (_probe_parameters(node, ["--ros-args", "-p", f"use_sim_time:={v}", "--", *sys.argv[1:]])
                             ["use_sim_time"].value for v in ("true", "false"))
    if with_true == with_false:
        values["use_sim_time"] = with_true
    return values


def _probe_parameters(node: Node, own_args: list[str] | None = None) -> dict[str, Parameter]:
    probe = Node(node.get_name(), namespace=node.get_namespace(), context=node.context, cli_args=own_args,
                 use_global_arguments=own_args is None, automatically_declare_parameters_from_overrides=True,
                 start_parameter_services=False, enable_rosout=False)
    try:
        return probe.get_parameters_by_prefix("")
    finally:
        probe.destroy_node()


class LiveParameters:
    """Accepted run-time changes of live parameters, queued until the node's next step."""

    def __init__(self, node: Node, section: str, values: dict[str, ParamValue],
                 validate: Validator | None = None) -> None:
        self.section = section
        self.values = dict(values)  # as applied (the node's view), updated by take_changes
        self._specs = section_specs(section)
        self._defaults = node_defaults(section)
        self._validate = validate
        self._pending: dict[str, ParamValue] = {}
        self._lock = threading.Lock()
        self._source = f"parameters of node '{node.get_fully_qualified_name()}'"
        node.add_on_set_parameters_callback(self._on_set)

    def check(self, changes: Mapping[str, object]) -> tuple[dict[str, ParamValue], str | None]:
        """Coerced values of ``changes``, or the reason they are refused (no rclpy needed)."""
        with self._lock:
            candidate = {**self.values, **self._pending}
        coerced: dict[str, ParamValue] = {}
        for name, value in changes.items():
            spec = self._specs.get(name)
            if spec is None or not spec.live:
                return {}, f"{name} is read once at start-up; restart the node to change it"
            try:
                coerced[name] = coerce(value, self._defaults[name], self._source, name)
            except ConfigError as exc:
                return {}, str(exc)
            problem = spec.problem(coerced[name])
            if problem:
                return {}, f"{name}: {problem}"
        if self._validate is not None:
            reason = self._validate({**candidate, **coerced})
            if reason:
                return {}, reason
        return coerced, None

    def _on_set(self, parameters: list[Parameter]) -> SetParametersResult:
        coerced, reason = self.check({p.name: p.value for p in parameters})
        if reason:
            return SetParametersResult(successful=False, reason=reason)
        with self._lock:
            self._pending.update(coerced)
        return SetParametersResult(successful=True)

    def take_changes(self) -> dict[str, ParamValue]:
        """The changes accepted since the last call (``{}`` when none); the node applies them now."""
        with self._lock:
            changes, self._pending = self._pending, {}
        self.values.update(changes)
        return changes


def wall_clock():
    """A steady clock for timers that must tick in wall time even under ``use_sim_time``
    (diagnostics, discovery, flushing): sim time stands still until the plant publishes
    /clock, and a recorder that waited for it would deadlock the lockstep start."""
    from rclpy.clock import Clock, ClockType

    return Clock(clock_type=ClockType.STEADY_TIME)
