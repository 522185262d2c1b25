"""Keep every run and every test on a DDS domain of its own, with localhost-only discovery.

A domain id is leased with an exclusive file lock, so two runs (or two test processes) on one
machine never share a domain while both are alive; the lock vanishes with the process.

The project leases only ids in ``LEASED_DOMAIN_IDS`` (101..231), so a user who picks an id in
0..100 for their own ROS 2 work never meets a run or test of this project there. Asked for a
particular id (``scripts/graph --domain-id N``), the lease takes exactly that one, or refuses
while another run of the project holds it.
"""
from __future__ import annotations

import contextlib
import fcntl
import os
import random
import tempfile
from importlib import resources
from collections.abc import Iterator
from pathlib import Path

import rclpy
from rclpy.context import Context

# Fast DDS accepts domain ids 0..232 (port arithmetic); 0 is the ROS default and 1..100 are left to
# users (README "Choosing a DDS domain"), so the project's own runs and tests lease from the rest.
LEASED_DOMAIN_IDS = range(101, 232)
MAX_DOMAIN_ID = 232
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


def _try_lock(domain_id: int) -> DomainLease | None:
    lock_file = open(_LOCK_DIR / f"{domain_id}.lock", "w")
    try:
        fcntl.flock(lock_file, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except BlockingIOError:
        lock_file.close()
        return None
    return DomainLease(domain_id, lock_file)


def lease_domain_id(domain_id: int | None = None) -> DomainLease:
    """Lease ``domain_id``, or a free id of ``LEASED_DOMAIN_IDS`` in a random order.

    Raises:
        RuntimeError: the asked-for id is held by another run, or no id is free.
    """
    _LOCK_DIR.mkdir(parents=True, exist_ok=True)
    if domain_id is not None:
        if not 0 <= domain_id <= MAX_DOMAIN_ID:
            raise RuntimeError(f"domain id {domain_id} is not valid (expected 0..{MAX_DOMAIN_ID})")
        lease = _try_lock(domain_id)
        if lease is None:
            raise RuntimeError(f"domain id {domain_id} is in use by another run of this project; "
                               "choose another or omit it to lease a free one")
        return lease
    candidates = list(LEASED_DOMAIN_IDS)
    random.shuffle(candidates)
    for candidate in candidates:
        lease = _try_lock(candidate)
        if lease is not None:
            return lease
    raise RuntimeError(f"no free ROS domain id in {LEASED_DOMAIN_IDS.start}..{LEASED_DOMAIN_IDS.stop - 1}")


#: Fast DDS's variable naming an XML file of default profiles (read when a participant is created).
PROFILES_ENV = "FASTRTPS_DEFAULT_PROFILES_FILE"


def dds_profiles_file() -> str:
    """The project's Fast DDS profile (``config/fastdds_profiles.xml``: 50 ms heartbeats, so the
    acknowledgements a finishing node waits for come in milliseconds, not Fast DDS's 3 s)."""
    return str(resources.files("ev_climate_ros").joinpath("config", "fastdds_profiles.xml"))


def isolated_environ(domain_id: int, base: dict[str, str] | None = None) -> dict[str, str]:
    """Environment for a child process of a run: its domain id, localhost-only discovery, the
    project's Fast DDS profile (unless the environment names its own)."""
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_LOCALHOST_ONLY", None)  # deprecated in Jazzy; conflicts with the range setting
    env.setdefault(PROFILES_ENV, dds_profiles_file())
    return env


@contextlib.contextmanager
def isolated_context() -> Iterator[Context]:
    """An initialised rclpy Context on a leased domain, localhost-only; shut down on exit."""
    lease = lease_domain_id()
    # rmw reads the discovery range and the profile from the environment when the context is initialised.
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.setdefault(PROFILES_ENV, dds_profiles_file())
    context = Context()
    rclpy.init(context=context, domain_id=lease.domain_id)
    try:
        yield context
    finally:
        if context.ok():
            rclpy.shutdown(context=context)
        lease.release()
