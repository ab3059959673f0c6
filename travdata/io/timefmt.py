"""Formatting of integer-nanosecond times for messages people read."""

from __future__ import annotations

from datetime import UTC, datetime


def format_time_ns(t_ns: int | None) -> str:
    """'t=1700000001.250000000 s (2023-11-14 22:13:21.250 UTC)', or 'unknown time'."""
    if t_ns is None:
        return "unknown time"
    secs, nanos = divmod(int(t_ns), 1_000_000_000)
    wall = datetime.fromtimestamp(t_ns / 1e9, tz=UTC).strftime("%Y-%m-%d %H:%M:%S.%f")[:-3]
    return f"t={secs}.{nanos:09d} s ({wall} UTC)"


__all__ = ["format_time_ns"]
