"""Message stamps: ``builtin_interfaces/Time`` <-> integer nanoseconds of sim time."""

from __future__ import annotations

from builtin_interfaces.msg import Time


def time_msg(stamp_ns: int) -> Time:
    """Build a ``builtin_interfaces/Time`` of an integer nanosecond stamp (sim time)."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def stamp_ns_of(stamp) -> int:
    """Integer nanoseconds of a ``builtin_interfaces/Time``."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec
