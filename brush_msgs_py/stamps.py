"""Time stamps: integer nanoseconds <-> ``builtin_interfaces/msg/Time``."""

from __future__ import annotations

from typing import Any

__all__ = ["to_stamp", "stamp_to_ns"]

_NS = 1_000_000_000


def to_stamp(value: Any) -> Any:
    """A ``builtin_interfaces/msg/Time`` from integer ns, float seconds, a Time, or None (zero).

    Negative times floor to (sec < 0, 0 <= nanosec < 1e9) as ROS defines them.
    """
    from builtin_interfaces.msg import Time

    if value is None:
        return Time()
    if isinstance(value, Time):
        return value
    if hasattr(value, "to_msg"):  # rclpy.time.Time
        return value.to_msg()
    if isinstance(value, float):
        ns = round(value * _NS)
    else:
        ns = int(value)
    sec, nanosec = divmod(ns, _NS)
    return Time(sec=int(sec), nanosec=int(nanosec))


def stamp_to_ns(stamp: Any) -> int:
    """Integer nanoseconds of a ``builtin_interfaces/msg/Time`` (or anything with sec, nanosec)."""
    return int(stamp.sec) * _NS + int(stamp.nanosec)
