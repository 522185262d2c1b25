"""Keep every run and every test on a DDS domain of its own, with localhost-only discovery.

A domain id is leased with an exclusive file lock, so two runs (or two test processes) on one
machine never share a domain while both are alive; the lock vanishes with the process.
"""
from __future__ import annotations

import contextlib
import fcntl
import os
import random
import tempfile
from collections.abc import Iterator
from pathlib import Path

import rclpy
from rclpy.context import Context

# Fast DDS accepts domain ids 0..232 (port arithmetic); 0 is the ROS default, so leave it to others.
_DOMAIN_IDS = range(1, 232)
_LOCK_DIR = Path(tempfile.gettempdir()) / "ev_climate_domains"


class DomainLease:
    """An exclusive hold on one ROS domain id for the lifetime of this object (or process)."""

    def __init__(self, domain_id: int, lock_file) -> None:
        self.domain_id = domain_id
        self._lock_file = lock_file

    def release(self) -> None:
        """Give the domain id back."""
        if self._lock_file is not None:
            self._lock_file.close()
            self._lock_file = None


def lease_domain_id() -> DomainLease:
    """Lease a free domain id, trying them in a random order; raises RuntimeError if none is free."""
    _LOCK_DIR.mkdir(parents=True, exist_ok=True)
    candidates = list(_DOMAIN_IDS)
    random.shuffle(candidates)
    for domain_id in candidates:
        lock_file = open(_LOCK_DIR / f"{domain_id}.lock", "w")
        try:
            fcntl.flock(lock_file, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            lock_file.close()
            continue
        return DomainLease(domain_id, lock_file)
    raise RuntimeError(f"no free ROS domain id in {_DOMAIN_IDS.start}..{_DOMAIN_IDS.stop - 1}")


def isolated_environ(domain_id: int, base: dict[str, str] | None = None) -> dict[str, str]:
    """Environment for a child process of a run: its domain id, localhost-only discovery."""
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_LOCALHOST_ONLY", None)  # deprecated in Jazzy; conflicts with the range setting
    return env


@contextlib.contextmanager
def isolated_context() -> Iterator[Context]:
    """An initialised rclpy Context on a leased domain, localhost-only; shut down on exit."""
    lease = lease_domain_id()
    # rmw reads the discovery range from the environment when the context is initialised.
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    context = Context()
    rclpy.init(context=context, domain_id=lease.domain_id)
    try:
        yield context
    finally:
        if context.ok():
            rclpy.shutdown(context=context)
        lease.release()
