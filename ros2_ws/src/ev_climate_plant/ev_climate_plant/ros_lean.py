"""Entity options that keep rclpy's executor overhead small on the lockstep graph.

rclpy rebuilds its wait set from every entity of a node before each wait; by default a node
carries seven parameter/type-description services and every publisher and subscription two QoS
event handlers. In a loop that exchanges ~10 messages per simulated second those dominate the
step time, so the graph's nodes start without them: parameters are set at start (overrides,
``--ros-args -p``), and a QoS mismatch shows up as a missing topic in the bag and a timeout
count in /diagnostics instead of a log line.
"""
from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.event_handler import PublisherEventCallbacks, SubscriptionEventCallbacks
from rclpy.node import Node
from rclpy.publisher import Publisher
from rclpy.qos import QoSProfile
from rclpy.subscription import Subscription


def lean_node_kwargs(kwargs: dict[str, Any]) -> dict[str, Any]:
    """Node keyword arguments without the parameter services (a caller may still ask for them)."""
    return {"start_parameter_services": False, **kwargs}


def lean_publisher(node: Node, msg_type: type, topic: str, qos: QoSProfile | int) -> Publisher:
    """A publisher without QoS event handlers."""
    return node.create_publisher(msg_type, topic, qos,
                                 event_callbacks=PublisherEventCallbacks(use_default_callbacks=False))


def lean_subscription(node: Node, msg_type: type, topic: str, callback: Callable, qos: QoSProfile | int,
                      **kwargs: Any) -> Subscription:
    """A subscription without QoS event handlers (``kwargs``: e.g. ``raw=True``)."""
    return node.create_subscription(msg_type, topic, callback, qos, **kwargs,
                                    event_callbacks=SubscriptionEventCallbacks(use_default_callbacks=False))
