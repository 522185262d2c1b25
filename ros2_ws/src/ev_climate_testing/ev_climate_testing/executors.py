"""Real nodes spinning on one executor in the test's process, destroyed on exit."""
from __future__ import annotations

import contextlib
from collections.abc import Iterator

from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node


@contextlib.contextmanager
def spinning(context: Context, *nodes: Node) -> Iterator[SingleThreadedExecutor]:
    """An executor with ``nodes``; executor and nodes are destroyed on exit."""
    executor = SingleThreadedExecutor(context=context)
    for node in nodes:
        executor.add_node(node)
    try:
        yield executor
    finally:
        executor.shutdown()
        for node in nodes:
            node.destroy_node()
