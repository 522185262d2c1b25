"""Fixtures and test tiers shared by every test directory (tests/ and ros2_ws/src/*/test).

Tiers (markers registered in pyproject.toml); every test is either ``integration`` or ``pure``:

- ``integration``: creates an rclpy Context, talks DDS or starts a graph of processes.
  Applied to every test using the ``ros_context`` / ``domain_id`` fixtures, to every test
  in ``tests/`` (that directory holds the cross-package graph tests) not marked ``pure``,
  and by explicit marks elsewhere. A test without the mark that calls ``rclpy.init``
  fails, so the pure tier cannot silently start DDS.
- ``pure``: every other test, wherever it lives (in ``tests/`` by an explicit mark).
- ``slow``: pure but takes seconds each: the tests using the ``runs`` fixture (the
  closed loops of ev_climate_mpc/test/conftest.py), and explicit marks.

``scripts/test -m "not integration and not slow"`` is the fast tier, ``-m pure`` (the same as
``-m "not integration"``) the pure tier; ``scripts/test`` runs all.
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Callable, Iterator

import pytest

# Before any rclpy.init: keep discovery on this host (also inherited by child processes).
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'

_GRAPH_TEST_DIR = Path(__file__).resolve().parent / 'tests'
_CONTEXT_FIXTURES = frozenset({'ros_context', 'domain_id'})
_SLOW_FIXTURES = frozenset({'runs'})


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """Mark the tiers: integration (ROS context fixtures, tests/ unless marked pure) or pure;
    slow (long fixtures). A test marked pure that uses a ROS context is refused."""
    for item in items:
        fixtures = set(getattr(item, 'fixturenames', ()))
        marked_pure = item.get_closest_marker('pure') is not None
        if marked_pure and (_CONTEXT_FIXTURES & fixtures or item.get_closest_marker('integration')):
            raise pytest.UsageError(f'{item.nodeid} is marked pure but uses a ROS context or is marked integration')
        in_graph_tests = _GRAPH_TEST_DIR in Path(str(item.path)).resolve().parents
        if _CONTEXT_FIXTURES & fixtures or (in_graph_tests and not marked_pure):
            item.add_marker(pytest.mark.integration)
        elif item.get_closest_marker('integration') is None:
            item.add_marker(pytest.mark.pure)
        if _SLOW_FIXTURES & fixtures:
            item.add_marker(pytest.mark.slow)


@pytest.fixture(autouse=True)
def _pure_tier_starts_no_ros(request: pytest.FixtureRequest,
                             monkeypatch: pytest.MonkeyPatch) -> None:
    """Outside the integration tier, rclpy.init raises: a pure test must not start DDS."""
    if request.node.get_closest_marker('integration') is not None:
        return
    import rclpy

    def refuse(*_args: object, **_kwargs: object) -> None:
        raise RuntimeError(f'{request.node.nodeid} calls rclpy.init but is not marked '
                           '@pytest.mark.integration')

    monkeypatch.setattr(rclpy, 'init', refuse)


@pytest.fixture
def domain_id() -> Iterator[int]:
    """A domain id leased for this test (no other run or test on the machine holds it)."""
    from ev_climate_ros.isolation import lease_domain_id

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
    """Poll ``predicate`` (running ``step`` between polls) until true or the timeout [s]."""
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
