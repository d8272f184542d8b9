"""QoS profiles from the topic contract and exact sample-time <-> builtin Time conversion."""
from __future__ import annotations

import math
from fractions import Fraction
from typing import TYPE_CHECKING

from builtin_interfaces.msg import Time
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

if TYPE_CHECKING:
    from ris_twin.io import TopicSpec

__all__ = ["qos_profile", "seconds_from_stamp", "stamp_from_ns", "stamp_from_seconds", "ns_from_seconds"]

_NS = 1_000_000_000


def qos_profile(spec: TopicSpec, *, depth: int | None = None) -> QoSProfile:
    """The rclpy QoS of a contract topic (keep_last ``depth``, default the contract's)."""
    q = spec.qos
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=q.depth if depth is None else depth,
        reliability=ReliabilityPolicy.RELIABLE if q.reliability == "reliable" else ReliabilityPolicy.BEST_EFFORT,
        durability=(DurabilityPolicy.TRANSIENT_LOCAL if q.durability == "transient_local"
                    else DurabilityPolicy.VOLATILE),
    )


def ns_from_seconds(t: float) -> int:
    """Integer nanoseconds of a sample time, rounded once from the float's exact value (no float error)."""
    if not math.isfinite(t):
        msg = f"sample time {t!r} is not finite"
        raise ValueError(msg)
    return round(Fraction(t) * _NS)


def stamp_from_ns(ns: int) -> Time:
    """builtin_interfaces/Time of integer nanoseconds (sec may be negative, nanosec in [0, 1e9))."""
    sec, nanosec = divmod(int(ns), _NS)
    return Time(sec=sec, nanosec=nanosec)


def stamp_from_seconds(t: float) -> Time:
    """builtin_interfaces/Time of a sample time in seconds, exact to the nanosecond."""
    return stamp_from_ns(ns_from_seconds(t))


def seconds_from_stamp(stamp: Time) -> float:
    """Seconds of a builtin Time (the nearest float)."""
    return float(Fraction(stamp.sec * _NS + stamp.nanosec, _NS))
