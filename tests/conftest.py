"""Shared fixtures of the integration tests: one isolated ROS context per test."""
from __future__ import annotations

from collections.abc import Iterator

import pytest
from rclpy.context import Context

from ev_climate_tools.ros_isolation import isolated_context


@pytest.fixture
def ros_context() -> Iterator[Context]:
    """A Context of its own, on a leased domain id, localhost-only discovery."""
    with isolated_context() as context:
        yield context
