"""Seconds <-> builtin_interfaces/Time parts: the one conversion every node uses.

A float time is split into (sec, nanosec) by flooring and rounding the fraction to the
nanosecond, carrying into sec when it rounds up to a whole second (2.99999999999998 s is
3 s 0 ns, not 2 s 0 ns). Plain ints, so it serves rclpy messages and rosbags' types alike.
"""
from __future__ import annotations

import math

NS_PER_S = 1_000_000_000


def to_msg_parts(t: float) -> tuple[int, int]:
    """(sec, nanosec) of a time in seconds; ValueError for a non-finite one."""
    t = float(t)
    if not math.isfinite(t):
        raise ValueError(f"a stamp must be a finite time in seconds, got {t}")
    sec = math.floor(t)
    nanosec = int(round((t - sec) * 1e9))
    if nanosec >= NS_PER_S:
        sec, nanosec = sec + 1, nanosec - NS_PER_S
    return int(sec), nanosec


def to_seconds(stamp) -> float:
    """Seconds of anything with .sec and .nanosec (a Time message, a rosbags Time)."""
    return stamp.sec + stamp.nanosec * 1e-9


def to_nanoseconds(stamp) -> int:
    """Nanoseconds of anything with .sec and .nanosec, exactly (no float in between)."""
    return stamp.sec * NS_PER_S + stamp.nanosec
