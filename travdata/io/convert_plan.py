"""First pass over one log: which topics feed which roles, every non-image sample, and the frame plan.

The plan says, for each frame of the output grid, whether it is kept (every role within its staleness limit),
why it was dropped otherwise, which image messages it takes, and how frames group into episodes. Images are
not decoded here (only their stamps are read); the second pass decodes just the frames the plan keeps.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from travdata.errors import CorruptLogError, MissingTopicError, TravdataError, UnknownMessageTypeError
from travdata.io import features as F
from travdata.io.decode import DecodeError, decoder_for, stamp_ns
from travdata.io.log_types import LogMessage, LogReader, TopicInfo
from travdata.io.mapping import INTERPOLATION, TopicMapping
from travdata.io.resample import (
    INF_NS,
    NS,
    Stream,
    episode_runs,
    frame_grid,
    sample_hold,
    sample_linear,
    sample_nearest,
    silence_mask,
    sort_stream,
)
from travdata.io.timefmt import format_time_ns

IMAGE_ROLES = ("color", "depth")


@dataclass
class RolePlan:
    """One role's resolved topic, sorted samples, and per-frame sampling result."""

    role: str
    topic: str
    msgtype: str
    stream: Stream | None = None
    original_index: np.ndarray | None = None
    """For image roles: the message ordinal (on its topic) of each sorted sample."""
    frame_values: dict[str, np.ndarray] = field(default_factory=dict)
    """Feature -> (n_frames, ...) resampled values (non-image roles)."""
    frame_image_ordinal: np.ndarray | None = None
    """Image roles: (n_frames,) message ordinal chosen for each frame."""
    staleness_ns: np.ndarray | None = None
    """(n_frames,) how stale this role is at each frame."""
    image_shape: tuple[int, ...] | None = None
    joint_names: tuple[str, ...] = ()


@dataclass
class LogPlan:
    """Everything the second pass needs to write one log's frames."""

    roles: dict[str, RolePlan]
    grid_ns: np.ndarray
    keep: np.ndarray
    drop_reasons: dict[str, int]
    episodes: list[tuple[int, int]]
    message_count: int

    @property
    def kept_frames(self) -> int:
        """Frames that land in the dataset."""
        return sum(b - a for a, b in self.episodes)

    def worst_staleness_s(self) -> dict[str, float]:
        """Role -> worst staleness among kept frames, seconds."""
        kept = np.zeros(self.grid_ns.size, dtype=bool)
        for a, b in self.episodes:
            kept[a:b] = True
        out = {}
        for role, plan in self.roles.items():
            if plan.staleness_ns is not None and kept.any():
                out[role] = float(plan.staleness_ns[kept].max()) / NS
        return out


def resolve_topics(reader: LogReader, mapping: TopicMapping,
                   topics: dict[str, TopicInfo] | None = None) -> dict[str, tuple[str, str]]:
    """Role -> (topic, msgtype) for each active role present in the log; raises for missing required roles.

    `topics` is the reader's topic table when the caller already has it.
    """
    topics = reader.topics() if topics is None else topics
    where = ", ".join(str(p) for p in reader.paths)
    resolved: dict[str, tuple[str, str]] = {}
    for role, rm in mapping.active_roles().items():
        topic = next((t for t in rm.topics if t in topics), None)
        if topic is None:
            if rm.required:
                raise MissingTopicError(
                    f"{where}: none of the topics mapped to {role} ({', '.join(rm.topics)}) is in the log. "
                    f"The log has: {', '.join(sorted(topics)) or 'no topics'}. "
                    "Map other topic names with --mapping FILE (see schemas/topic_mapping.schema.json)."
                )
            continue
        msgtype = topics[topic].msgtype
        try:
            decoder_for(role, msgtype)
        except UnknownMessageTypeError as exc:
            raise UnknownMessageTypeError(f"{where}: topic {topic}: {exc}") from exc
        resolved[role] = (topic, msgtype)
    return resolved


def _message_time(msg: LogMessage, decoded: Any, use_header: bool) -> int:
    if not use_header:
        return msg.log_time_ns
    stamp = getattr(decoded, "stamp_ns", None)
    if stamp is None and hasattr(decoded, "header"):
        stamp = stamp_ns(decoded.header)
    return int(stamp) if stamp else msg.log_time_ns


def _role_values(role: str, sample: Any) -> dict[str, np.ndarray]:
    if role == "odometry":
        return {F.POSE: np.array([sample.x, sample.y, sample.yaw]),
                F.VELOCITY: np.array([sample.vx, sample.vy, sample.yaw_rate])}
    if role == "command":
        return {F.ACTION: np.array([sample.vx, sample.vy, sample.yaw_rate])}
    if role == "goal":
        return {F.GOAL: np.array([sample.x, sample.y])}
    if role == "imu":
        return {F.IMU_ORIENTATION: np.asarray(sample.orientation_xyzw, dtype=np.float64),
                F.IMU_ANGULAR_VELOCITY: np.asarray(sample.angular_velocity, dtype=np.float64),
                F.IMU_LINEAR_ACCELERATION: np.asarray(sample.linear_acceleration, dtype=np.float64)}
    if role == "locomotion_state":
        return {F.LOCO_JOINT_TARGETS: np.asarray(sample.joint_targets, dtype=np.float64),
                F.LOCO_GAIT_PHASE: np.array([sample.gait_phase])}
    if role == "ground_truth":
        return {F.GT_FRICTION: np.array([sample.friction]), F.GT_ON_POOL: np.array([float(sample.on_pool)]),
                F.GT_COLLISION: np.array([float(sample.collision)])}
    raise TravdataError(f"no value extraction for role {role!r}")


def _joint_values(sample: Any, names: tuple[str, ...], where: str) -> dict[str, np.ndarray]:
    n = len(names)
    if tuple(sample.names) != names:
        index = {name: i for i, name in enumerate(sample.names)}
        missing = [nm for nm in names if nm not in index]
        if missing:
            raise CorruptLogError(f"{where}: joint_states lacks joints {missing} that earlier messages had")
        order = np.array([index[nm] for nm in names])
    else:
        order = np.arange(n)

    def pick(values: np.ndarray) -> np.ndarray:
        return np.asarray(values, dtype=np.float64)[order] if len(values) else np.full(n, np.nan)

    return {F.JOINT_POSITION: pick(sample.position), F.JOINT_VELOCITY: pick(sample.velocity)}


def read_samples(reader: LogReader, resolved: dict[str, tuple[str, str]], mapping: TopicMapping,
                 on_message: Callable[[int], None] | None = None) -> tuple[dict[str, RolePlan], np.ndarray, int]:
    """Pass 1: decode every non-image message and the stamps of image messages.

    Returns role plans with sorted streams, all message times (for silence detection), and the message count.
    """
    use_header = mapping.time_source == "header"
    topic_role = {topic: role for role, (topic, _t) in resolved.items()}
    decoders = {role: decoder_for(role, msgtype) for role, (_topic, msgtype) in resolved.items()}
    times: dict[str, list[int]] = {r: [] for r in resolved}
    values: dict[str, dict[str, list[np.ndarray]]] = {r: {} for r in resolved}
    plans = {role: RolePlan(role, topic, msgtype) for role, (topic, msgtype) in resolved.items()}
    all_times: list[int] = []
    count = 0
    for msg in reader.messages(list(topic_role)):
        role = topic_role[msg.topic]
        count += 1
        if on_message is not None and count % 256 == 0:
            on_message(256)
        all_times.append(msg.log_time_ns)
        where = f"{msg.source}: topic {msg.topic} at {format_time_ns(msg.log_time_ns)}"
        obj = msg.decode()
        try:
            if role in IMAGE_ROLES:
                if plans[role].image_shape is None:
                    image = decoders[role](obj)
                    plans[role].image_shape = tuple(image.shape)
                t = _message_time(msg, obj, use_header)
                times[role].append(t)
                continue
            sample = decoders[role](obj)
        except DecodeError as exc:
            raise CorruptLogError(f"{where}: {exc}") from exc
        t = _message_time(msg, sample, use_header)
        if role == "joints":
            if not plans[role].joint_names:
                plans[role].joint_names = tuple(sample.names)
            row = _joint_values(sample, plans[role].joint_names, where)
        else:
            row = _role_values(role, sample)
        times[role].append(t)
        for key, v in row.items():
            values[role].setdefault(key, []).append(v)
    if on_message is not None:
        on_message(count % 256)
    if count == 0:
        raise CorruptLogError(
            f"{', '.join(str(p) for p in reader.paths)}: the log holds no messages on the mapped topics "
            f"({', '.join(topic_role)}); is it empty?"
        )
    for role, plan in plans.items():
        stacked = {k: np.stack(v) for k, v in values[role].items()}
        plan.stream, plan.original_index = sort_stream(np.array(times[role], dtype=np.int64), stacked)
    return plans, np.array(all_times, dtype=np.int64), count


def plan_frames(plans: dict[str, RolePlan], all_times_ns: np.ndarray, mapping: TopicMapping,
                fps: float, message_count: int) -> LogPlan:
    """Sample every role on the frame grid, decide which frames are kept and split them into episodes."""
    active = mapping.active_roles()
    starts, ends = [], []
    for role, plan in plans.items():
        t = plan.stream.times_ns
        if t.size == 0:
            continue
        starts.append(int(t[0]))
        limit = active[role].max_staleness_s
        if INTERPOLATION[role] == "hold":
            ends.append(INF_NS if limit is None else int(t[-1]) + int(limit * NS))
        else:
            ends.append(int(t[-1]))
    grid = frame_grid(max(starts), min(ends), fps) if starts else np.zeros(0, dtype=np.int64)
    keep = np.ones(grid.size, dtype=bool)
    reasons = np.full(grid.size, "", dtype=object)
    silent = silence_mask(all_times_ns, grid, int(mapping.gap_s * NS))
    reasons[silent] = f"gap > {mapping.gap_s:g} s"
    keep &= ~silent
    for role in (r for r in active if r in plans):
        plan = plans[role]
        stream = plan.stream
        mode = INTERPOLATION[role]
        if mode == "nearest":
            idx, stale = sample_nearest(stream.times_ns, grid)
            plan.frame_image_ordinal = plan.original_index[np.clip(idx, 0, None)] if idx.size else idx
        elif mode == "hold":
            idx, stale = sample_hold(stream.times_ns, grid)
            plan.frame_values = {k: v[np.clip(idx, 0, None)] for k, v in stream.values.items()}
        else:
            stale = None
            for key, v in stream.values.items():
                out, s = sample_linear(stream.times_ns, v, grid, angular=False)
                if key == F.POSE:
                    yaw, _ = sample_linear(stream.times_ns, v[:, 2], grid, angular=True)
                    out[:, 2] = yaw
                if key == F.IMU_ORIENTATION:
                    out /= np.linalg.norm(out, axis=1, keepdims=True).clip(1e-12)
                plan.frame_values[key] = out
                stale = s
            if stale is None:
                stale = np.full(grid.size, INF_NS)
        plan.staleness_ns = stale
        limit = active[role].max_staleness_s
        bad = stale >= INF_NS if limit is None else stale > int(limit * NS)
        newly = bad & keep
        reasons[newly] = f"{role} stale" if limit is not None else f"{role} missing"
        keep &= ~bad
    runs_all = episode_runs(keep, np.zeros(grid.size, dtype=bool), 1)
    runs = [(a, b) for a, b in runs_all if b - a >= mapping.min_episode_frames]
    drop_reasons: dict[str, int] = {}
    for r in reasons[~keep]:
        drop_reasons[r] = drop_reasons.get(r, 0) + 1
    short = sum(b - a for a, b in runs_all) - sum(b - a for a, b in runs)
    if short:
        drop_reasons[f"episode shorter than {mapping.min_episode_frames} frames"] = short
    return LogPlan(plans, grid, keep, drop_reasons, runs, message_count)


__all__ = ["IMAGE_ROLES", "LogPlan", "RolePlan", "plan_frames", "read_samples", "resolve_topics"]
