"""rclpy QoSProfile <-> rosbag2 QoS dicts (metadata version 9 field names and enum strings).

rosbag2 stores each topic's *offered* QoS profiles (one per publisher) as a list of
dicts with keys ``history, depth, reliability, durability, deadline, lifespan,
liveliness, liveliness_lease_duration, avoid_ros_namespace_conventions``; enums as
lower-case strings (``keep_last``, ``reliable``, ``transient_local``, ...), durations
as ``{sec, nsec}`` with infinity ``{sec: 9223372036, nsec: 854775807}``.
"""

from __future__ import annotations

from typing import Any, Iterable

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from .records import QosDict

INFINITE_NS = 2**63 - 1


def duration_to_dict(duration: Duration) -> dict[str, int]:
    """``{sec, nsec}`` of an rclpy Duration (infinite -> 9223372036 / 854775807)."""
    sec, nsec = divmod(int(duration.nanoseconds), 10**9)
    return {'sec': sec, 'nsec': nsec}


def dict_to_duration(value: dict[str, int] | None) -> Duration:
    """rclpy Duration of a ``{sec, nsec}`` dict, clamped to the int64 range rmw uses."""
    if not value:
        return Duration(nanoseconds=0)
    ns = int(value.get('sec', 0)) * 10**9 + int(value.get('nsec', 0))
    return Duration(nanoseconds=min(ns, INFINITE_NS))


def _enum_from_key(enum_type: type, value: Any, default: Any) -> Any:
    """Enum member from a rosbag2 string (or legacy integer), ``default`` if unknown."""
    if isinstance(value, int):
        try:
            return enum_type(value)
        except ValueError:
            return default
    for member in enum_type:
        if member.short_key == str(value).lower():
            return member
    return default


def profile_to_dict(profile: QoSProfile) -> QosDict:
    """rosbag2 QoS dict of an rclpy QoSProfile (as offered by a publisher)."""
    return {
        'history': profile.history.short_key,
        'depth': int(profile.depth),
        'reliability': profile.reliability.short_key,
        'durability': profile.durability.short_key,
        'deadline': duration_to_dict(profile.deadline),
        'lifespan': duration_to_dict(profile.lifespan),
        'liveliness': profile.liveliness.short_key,
        'liveliness_lease_duration': duration_to_dict(profile.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(profile.avoid_ros_namespace_conventions),
    }


def dict_to_profile(qos: QosDict, default_depth: int = 10) -> QoSProfile:
    """rclpy QoSProfile of a rosbag2 QoS dict; unknown history becomes keep_last."""
    history = _enum_from_key(HistoryPolicy, qos.get('history'), HistoryPolicy.KEEP_LAST)
    if history in (HistoryPolicy.UNKNOWN, HistoryPolicy.SYSTEM_DEFAULT):
        history = HistoryPolicy.KEEP_LAST
    depth = int(qos.get('depth') or 0) or default_depth
    return QoSProfile(
        history=history,
        depth=depth,
        reliability=_enum_from_key(
            ReliabilityPolicy, qos.get('reliability'), ReliabilityPolicy.RELIABLE),
        durability=_enum_from_key(
            DurabilityPolicy, qos.get('durability'), DurabilityPolicy.VOLATILE),
        deadline=dict_to_duration(qos.get('deadline')),
        lifespan=dict_to_duration(qos.get('lifespan')),
        liveliness=_enum_from_key(
            LivelinessPolicy, qos.get('liveliness'), LivelinessPolicy.SYSTEM_DEFAULT),
        liveliness_lease_duration=dict_to_duration(qos.get('liveliness_lease_duration')),
        avoid_ros_namespace_conventions=bool(qos.get('avoid_ros_namespace_conventions', False)),
    )


def adapt_to_offers(offers: Iterable[QosDict], depth: int) -> QoSProfile:
    """A subscription/publisher QoS compatible with every offered profile.

    Like rosbag2's ``adapt_request_to_offers``: reliable only if every offer is
    reliable, transient_local only if every offer is transient_local (so latched
    samples are delivered to a late joiner); keep_last ``depth``, or keep_all for
    ``depth`` 0 (a reliable reader then back-pressures the writer instead of
    overwriting samples not yet taken).
    """
    offers = list(offers)
    reliable = bool(offers) and all(
        str(q.get('reliability')).lower() == 'reliable' for q in offers)
    latched = bool(offers) and all(
        str(q.get('durability')).lower() == 'transient_local' for q in offers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if depth == 0 else HistoryPolicy.KEEP_LAST,
        depth=max(depth, 1),
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )
