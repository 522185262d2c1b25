"""What the graph's node processes share: parameter declaration and ``main()``.

A configuration error while building the node is a one-line message and exit code 2 (no
traceback); Ctrl-C and an external shutdown end the process cleanly.
"""
from __future__ import annotations

import sys
import time
from collections.abc import Callable

import rclpy
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node

from .config import ConfigError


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


def declare_parameters(node: Node, table: dict[str, tuple[object, str]]) -> None:
    """Declare ``table`` (name -> (default, description with unit)) on ``node``.

    Float parameters also take integers (``-p factor:=50``); an override of the wrong type
    becomes a one-line ConfigError.
    """
    for name, (default, description) in table.items():
        descriptor = ParameterDescriptor(description=description, dynamic_typing=isinstance(default, float))
        try:
            node.declare_parameter(name, default, descriptor)
        except ParameterException as exc:
            raise ConfigError("parameters", name, str(exc), f"a {type(default).__name__}") from None
