"""Shared fixtures: one rclpy Context per test on its own DDS domain, local discovery only."""

from __future__ import annotations

import os
import time
from typing import Callable, Iterator

import pytest

# Before any rclpy.init: keep discovery on this host (also inherited by child processes).
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'



@pytest.fixture
def domain_id() -> Iterator[int]:
    """A domain id leased for this test (no other run or test on the machine holds it)."""
    from ev_climate_tools.ros_isolation import lease_domain_id

    lease = lease_domain_id()
    yield lease.domain_id
    lease.release()


@pytest.fixture
def ros_context(domain_id: int) -> Iterator[object]:
    """An initialised rclpy Context on ``domain_id``, shut down in teardown."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context, domain_id=domain_id)
    yield context
    context.try_shutdown()


def poll_until(predicate: Callable[[], bool], timeout_s: float,
             step: Callable[[], None] | None = None) -> bool:
    """Poll ``predicate`` (running ``step`` between polls) until true or timeout."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        if step is not None:
            step()
        else:
            time.sleep(0.01)
    return predicate()


@pytest.fixture
def wait_for() -> Callable[..., bool]:
    """The :func:`poll_until` helper (a fixture: test modules are imported by importlib)."""
    return poll_until
