"""What the graph's node processes share: ``run_node``, parameter declaration, readiness, lean entities.

A configuration error while building a node is a one-line message and exit code 2 (no
traceback); Ctrl-C and an external shutdown end the process cleanly.

Parameters: a node's parameters are a pydantic model (defaults, descriptions with units, ranges);
``declare_parameters`` declares every field to rclpy and validates the values through
``ev_climate_plant.validation``, so a bad ``-p name:=value`` names the parameter and its range.

Readiness: a node of the lockstep graph starts its part once its expected readers are matched
(so nothing it triggers goes unrecorded), or after a wall-clock timeout.

Lean entities: rclpy rebuilds its wait set from every entity of a node before each wait; by
default a node carries seven parameter/type-description services and every publisher and
subscription two QoS event handlers. In a loop that exchanges ~10 messages per simulated second
those dominate the step time, so the graph's nodes start without them: parameters are set at
start (overrides, ``--ros-args -p``), and a QoS mismatch shows up as a missing topic in the bag
and a timeout count in /diagnostics instead of a log line.
"""
from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any, TypeVar

import rclpy
from pydantic import BaseModel, ConfigDict
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile
from rclpy.subscription import Subscription

from ev_climate_plant.validation import STRICT_MODEL_CONFIG, ConfigError, describe_field, validate_model

__all__ = [
    "PARAMETERS_SOURCE", "NODE_PARAMETERS_CONFIG", "run_node", "declare_parameters",
    "ReadinessGate", "without_parameter_services", "publisher_without_qos_events", "subscription_without_qos_events",
]

ParametersT = TypeVar("ParametersT", bound=BaseModel)

#: What a ConfigError about a node parameter names as its source.
PARAMETERS_SOURCE = "parameters"
#: Settings of every node parameter model: strict types (no "1.5" for a number, no 1 for a
#: boolean; an integer is still a float), unknown keys are errors, immutable, no NaN/inf.
NODE_PARAMETERS_CONFIG = ConfigDict(**STRICT_MODEL_CONFIG, strict=True)


def run_node(prog: str, make_node: Callable[[], Node], args: list[str] | None = None,
             done: Callable[[Node], bool] | None = None, linger_s: float = 0.0) -> int:
    """Spin the node built by ``make_node`` until shutdown, or until ``done(node)``.

    Args:
        prog: program name for error messages.
        make_node: builds the node (after ``rclpy.init``); may raise ConfigError.
        args: command-line arguments for rclpy (``None``: ``sys.argv``).
        done: optional end condition, checked between callbacks.
        linger_s: wall time to keep spinning after ``done`` so reliable deliveries complete [s].
    Returns:
        The process exit code: 0, or 2 for a configuration error.
    """
    rclpy.init(args=args)
    try:
        node = make_node()
    except ConfigError as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        while rclpy.ok() and not (done is not None and done(node)):
            executor.spin_once(timeout_sec=0.1)
        linger_end = time.monotonic() + linger_s
        while rclpy.ok() and time.monotonic() < linger_end:
            executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def declare_parameters(node: Node, model: type[ParametersT]) -> ParametersT:
    """Declare every field of ``model`` as a parameter of ``node``; return the validated values.

    Each field's default is the parameter's default, its description (unit in [..]) and allowed
    values are the descriptor's description. Float fields also take integers (``-p factor:=50``).
    Raises:
        ConfigError: an override of the wrong type, or a value outside the field's constraints
            (one line naming the parameter and the allowed values).
    """
    values: dict[str, Any] = {}
    for name, info in model.model_fields.items():
        default = info.get_default(call_default_factory=True)
        allowed = describe_field(model, (name,))
        descriptor = ParameterDescriptor(description=f"{info.description}; {allowed}",
                                         dynamic_typing=isinstance(default, float))
        try:
            values[name] = node.declare_parameter(name, default, descriptor).value
        except ParameterException as exc:
            raise ConfigError(PARAMETERS_SOURCE, name, str(exc), allowed) from None
    return validate_model(model, values, PARAMETERS_SOURCE)


class ReadinessGate:
    """Opens once ``matched()`` has been true for ``grace_s``, or ``timeout_s`` after construction.

    A match is remembered: a reader that goes away later does not close the gate again.
    Times are wall times [s] of ``clock`` (``time.monotonic`` unless a test gives its own).
    """

    def __init__(self, matched: Callable[[], bool], timeout_s: float, grace_s: float = 0.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self._matched = matched
        self._timeout_s = timeout_s
        self._grace_s = grace_s
        self._clock = clock
        self._created = clock()
        self.matched_since: float | None = None  # when the readers were first all there [s]

    def is_open(self) -> bool:
        """True once the readers have been matched for the grace time, or the timeout has passed."""
        now = self._clock()
        if self.matched_since is None and self._matched():
            self.matched_since = now
        if self.matched_since is not None and now - self.matched_since >= self._grace_s:
            return True
        return now - self._created > self._timeout_s


def without_parameter_services(kwargs: dict[str, Any]) -> dict[str, Any]:
    """Node keyword arguments without the parameter services (a caller may still ask for them)."""
    return {"start_parameter_services": False, **kwargs}


def publisher_without_qos_events(node: Node, msg_type: type, topic: str, qos: QoSProfile | int) -> Publisher:
    """A publisher without QoS event handlers."""
    return node.create_publisher(msg_type, topic, qos,
                                 event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))


def subscription_without_qos_events(node: Node, msg_type: type, topic: str, callback: Callable,
                                    qos: QoSProfile | int, **kwargs: Any) -> Subscription:
    """A subscription without QoS event handlers (``kwargs``: e.g. ``raw=True``)."""
    return node.create_subscription(msg_type, topic, callback, qos, **kwargs,
                                    event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False))
