"""Which clock each role's messages are placed on: header stamps, log (receive) time, or log time shifted.

A log carries two clocks. Header stamps say when a sensor measured something; the recorder's log time says
when the message arrived. On a real robot they agree to within the transport latency. A simulator run
recorded by rosbag2 does not: header stamps are sim time (from 0 s) while log times are wall-clock receive
times, decades apart. Header-less topics (geometry_msgs/Twist on /cmd_vel) only have the log clock, so taking
each topic's own clock leaves them on another time axis and no frame has every role.

`choose_clocks` decides per role, with time_source 'header' (prefer header stamps):
  * a role whose messages have non-zero header stamps on the log's header clock uses them ("header");
  * a header-less role, a role whose stamps are all zero (a driver that never fills them, noted), or one whose
    stamps sit on a clock of their own (noted) uses log time ("log") when the header clock agrees with the log
    clock (|offset| <= AGREE_NS), else log time shifted onto the header clock by the measured offset
    ("log+offset"): the median of log_time - header_stamp over the header-clock roles' messages;
  * the shift needs a steady offset: if log_time - header_stamp drifts by more than DRIFT_NS over the log (a
    simulator slower or faster than real time), the shift would misplace the header-less roles, and the error
    says so and to pass --time-source log.
With time_source 'log' every role uses log time.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from travdata.errors import ConfigError

HEADER = "header"
LOG = "log"
LOG_OFFSET = "log+offset"
CLOCKS = (HEADER, LOG, LOG_OFFSET)
"""Values of LogSummary.clock_by_role."""

AGREE_NS = 1_000_000_000
"""Header and log clocks within this of each other (median offset) count as one clock: latencies are less."""
DRIFT_NS = 1_000_000_000
"""Largest spread (5th to 95th percentile) of log_time - header_stamp for which a constant shift is trusted."""


@dataclass(frozen=True)
class RoleTimes:
    """Both times of every message of one role, in the order read."""

    topic: str
    log_ns: np.ndarray
    """(N,) int64 receive times."""
    header_ns: np.ndarray | None
    """(N,) int64 header stamps (0 where the stamp is zero), or None when the message type has no header."""


@dataclass(frozen=True)
class ClockChoice:
    """The chosen time of every message, per role, and how it was chosen."""

    times_ns: dict[str, np.ndarray]
    """Role -> (N,) int64 times, same order as RoleTimes."""
    clock_by_role: dict[str, str]
    """Role -> one of CLOCKS."""
    notes: tuple[str, ...]
    """Plain-text notes for the summary (zero stamps, shifted topics, stamps on a clock of their own)."""
    offset_ns: int
    """Median log_time - header_stamp on the header clock (0 when there is no header clock)."""


def _median_ns(values: np.ndarray) -> int:
    return round(float(np.median(values)))


def _fmt_s(ns: float) -> str:
    return f"{ns / 1e9:.3f} s"


def choose_clocks(roles: Mapping[str, RoleTimes], time_source: str, where: str) -> ClockChoice:
    """Pick each role's clock (see the module docstring); `where` names the log in notes and errors."""
    if time_source == LOG:
        return ClockChoice({r: rt.log_ns for r, rt in roles.items()}, dict.fromkeys(roles, LOG), (), 0)
    if time_source != HEADER:
        raise ConfigError(f"{where}: time source must be 'header' or 'log', not {time_source!r}")
    notes: list[str] = []
    stamped: dict[str, np.ndarray] = {}  # role -> header stamps with zeros filled later
    offsets: dict[str, np.ndarray] = {}  # role -> log - header over its non-zero stamps
    for role, rt in roles.items():
        if rt.header_ns is None:
            continue
        nonzero = rt.header_ns != 0
        if not nonzero.any():
            notes.append(f"{rt.topic} ({role}): every header stamp is zero; used log time instead")
            continue
        stamped[role] = rt.header_ns
        offsets[role] = (rt.log_ns - rt.header_ns)[nonzero]
    header_roles = list(stamped)
    if header_roles:
        pooled = np.median(np.concatenate([offsets[r] for r in header_roles]))
        odd = [r for r in header_roles if abs(float(np.median(offsets[r])) - pooled) > AGREE_NS]
        for role in odd:
            notes.append(
                f"{roles[role].topic} ({role}): header stamps are {_fmt_s(float(np.median(offsets[role])))} off the "
                f"log clock, unlike the other stamped topics ({_fmt_s(pooled)}); used log time instead"
            )
            header_roles.remove(role)
    offset_ns = _median_ns(np.concatenate([offsets[r] for r in header_roles])) if header_roles else 0
    shift = abs(offset_ns) > AGREE_NS
    unstamped = [r for r in roles if r not in header_roles]
    if shift and unstamped:
        pooled = np.concatenate([offsets[r] for r in header_roles])
        spread = float(np.percentile(pooled, 95) - np.percentile(pooled, 5))
        if spread > DRIFT_NS:
            topics = ", ".join(roles[r].topic for r in unstamped)
            raise ConfigError(
                f"{where}: header stamps run {_fmt_s(offset_ns)} behind the log clock and the gap drifts by "
                f"{_fmt_s(spread)} over the log (a simulator not running in real time?), so {topics} (no usable "
                "header stamps) cannot be put on the header clock; pass --time-source log (time_source: log in a "
                "--mapping file) to use the recorder's time for every topic"
            )
    times: dict[str, np.ndarray] = {}
    clock_by_role: dict[str, str] = {}
    for role, rt in roles.items():
        if role in header_roles:
            t = stamped[role].copy()
            zero = t == 0
            if zero.any():
                t[zero] = rt.log_ns[zero] - _median_ns(offsets[role])
                notes.append(f"{rt.topic} ({role}): {int(zero.sum())} of {t.size} header stamps are zero; those "
                             "messages use log time on the header clock")
            times[role], clock_by_role[role] = t, HEADER
        elif shift:
            times[role], clock_by_role[role] = rt.log_ns - offset_ns, LOG_OFFSET
            notes.append(f"{rt.topic} ({role}): put on the header clock, {_fmt_s(offset_ns)} behind the log clock "
                         "(median log time - header stamp of the stamped topics)")
        else:
            times[role], clock_by_role[role] = rt.log_ns, LOG
    return ClockChoice(times, clock_by_role, tuple(notes), offset_ns)


__all__ = ["AGREE_NS", "CLOCKS", "DRIFT_NS", "HEADER", "LOG", "LOG_OFFSET", "ClockChoice", "RoleTimes",
           "choose_clocks"]
