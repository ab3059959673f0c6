"""Header and time stamps from any of the three deserialisers, as integer nanoseconds."""

from __future__ import annotations

from typing import Any

from travdata.io.decode.errors import DecodeError

_NS_PER_S = 1_000_000_000


def stamp_ns(header_or_time: Any) -> int:
    """Return a ROS time, or the stamp of a ROS header, as integer nanoseconds since the epoch.

    Accepts a `std_msgs/Header` (anything with a `.stamp`) or a time object itself: rosbags and
    mcap-ros2-support times carry `.sec`/`.nanosec`, mcap-ros1-support (genpy) times `.secs`/`.nsecs`.
    Integer nanoseconds keep the full precision of the stamp; float seconds would not.
    """
    time = getattr(header_or_time, "stamp", header_or_time)
    if hasattr(time, "sec") and hasattr(time, "nanosec"):
        sec, nsec = time.sec, time.nanosec
    elif hasattr(time, "secs") and hasattr(time, "nsecs"):
        sec, nsec = time.secs, time.nsecs
    else:
        raise DecodeError(
            f"{type(header_or_time).__name__} is neither a header nor a time: expected .stamp, "
            ".sec/.nanosec (ROS2, rosbags) or .secs/.nsecs (genpy)"
        )
    return int(sec) * _NS_PER_S + int(nsec)


__all__ = ["stamp_ns"]
