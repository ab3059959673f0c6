"""First pass over one log: which topics feed which roles, every non-image sample, and the frame plan.

The plan lists the kept frames of the output grid (every role within its staleness limit), counts the dropped
ones by reason, says which image message each kept frame takes and how frames group into episodes. Images are
not decoded here (only their stamps are read); the second pass decodes just the frames the plan keeps. What a
role's messages become (decoder, feature values, interpolation) is the role table's (travdata.io.decode.roles).

Planning is sparse: the timeline is first split at silences longer than the mapping's gap_s, frames are built
only inside the active stretches, and the frames inside silences are counted arithmetically. Memory and time
grow with the number of messages and kept frames, never with the time span (a week-long gap costs nothing).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from travdata.errors import CorruptLogError, MissingTopicError, UnknownMessageTypeError
from travdata.io.convert.clock import ClockChoice, RoleTimes, choose_clocks
from travdata.io.convert.mapping import ImageSource, TopicMapping
from travdata.io.convert.resample import (
    INF_NS,
    NS,
    FrameGrid,
    Stream,
    active_frames,
    episode_runs,
    sample_hold,
    sample_linear,
    sample_nearest,
    sort_stream,
)
from travdata.io.decode import ROLES, CameraInfoSample, DecodeError, camera_info_decoder, decoder_for, stamp_ns
from travdata.io.logs.log_types import LogReader, TopicInfo
from travdata.io.timefmt import format_time_ns


@dataclass
class RolePlan:
    """One role's (or camera's) resolved topic, sorted samples, and per-frame sampling result."""

    role: str
    """The role, or `cameras.<name>` for a camera of the mapping's cameras block."""
    topic: str
    msgtype: str
    image: ImageSource | None = None
    """Set for image sources (the color and depth roles, cameras): kind and feature."""
    camera_info: CameraInfoSample | None = None
    """The camera's first CameraInfo in this log, when its info topic is mapped and present."""
    info_topic: str | None = None
    stream: Stream | None = None
    original_index: np.ndarray | None = None
    """For image roles: the message ordinal (on its topic) of each sorted sample."""
    frame_values: dict[str, np.ndarray] = field(default_factory=dict)
    """Feature -> (n_kept, ...) resampled values at the kept frames (non-image roles)."""
    frame_image_ordinal: np.ndarray | None = None
    """Image roles: (n_kept,) message ordinal chosen for each kept frame."""
    staleness_ns: np.ndarray | None = None
    """(n_kept,) how stale this role is at each kept frame."""
    image_shape: tuple[int, ...] | None = None
    joint_names: tuple[str, ...] = ()
    """Component names of a role whose records are named (RoleSpec.named), from its first message: the joints'
    (JointState names) and the last action's (when published as a JointState; empty for a MultiArray)."""


@dataclass
class LogPlan:
    """Everything the second pass needs to write one log's frames; arrays cover the kept frames only."""

    roles: dict[str, RolePlan]
    frame_ns: np.ndarray
    """(n_kept,) int64 time of each kept frame, on the clocks in `clocks`."""
    episodes: list[tuple[int, int]]
    """[start, stop) ranges into the kept frames, one per episode, in time order."""
    grid_frames: int
    """Frames of the output grid over the span every role covers, counting those inside silences."""
    drop_reasons: dict[str, int]
    """Why grid frames were dropped -> how many (those inside silences under 'gap > X s')."""
    message_count: int
    clocks: ClockChoice | None = None

    @property
    def kept_frames(self) -> int:
        """Frames that land in the dataset."""
        return int(self.frame_ns.size)

    def worst_staleness_s(self) -> dict[str, float]:
        """Role -> worst staleness among kept frames, seconds."""
        return {role: float(plan.staleness_ns.max()) / NS for role, plan in self.roles.items()
                if plan.staleness_ns is not None and plan.staleness_ns.size}


@dataclass
class Samples:
    """Pass 1's result: every role's sorted samples, all message times on the chosen clocks, the clocks."""

    roles: dict[str, RolePlan]
    all_times_ns: np.ndarray
    """(M,) int64 time of every message read, on its role's chosen clock (for silence detection)."""
    message_count: int
    clocks: ClockChoice


def resolve_topics(reader: LogReader, mapping: TopicMapping,
                   topics: dict[str, TopicInfo] | None = None) -> dict[str, tuple[str, str]]:
    """Role -> (topic, msgtype) for each active role present in the log; raises for missing required roles.

    A role takes the first of its mapped topics that the log has and can decode; a mapped topic that the
    reader cannot decode (`reader.unreadable_topics()`) raises UnknownMessageTypeError naming file, topic and
    why, unless a later mapped topic of the same role is readable. `topics` is the reader's topic table when
    the caller already has it.
    """
    topics = reader.topics() if topics is None else topics
    unreadable = reader.unreadable_topics()
    where = ", ".join(str(p) for p in reader.paths)
    resolved: dict[str, tuple[str, str]] = {}
    for role, rm in mapping.active_sources().items():
        present = [t for t in rm.topics if t in topics]
        topic = next((t for t in present if t not in unreadable), None)
        if topic is None and present:
            bad = present[0]
            raise UnknownMessageTypeError(
                f"{where}: topic {bad} (mapped to {role}) cannot be decoded: {unreadable[bad]}. Fix the "
                f"definition when recording, or disable {role} or map another topic with --mapping FILE."
            )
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
            decoder_for(_decode_role(mapping, role), msgtype)
        except UnknownMessageTypeError as exc:
            raise UnknownMessageTypeError(f"{where}: topic {topic}: {exc}") from exc
        resolved[role] = (topic, msgtype)
    return resolved


def _decode_role(mapping: TopicMapping, key: str) -> str:
    image = mapping.image_sources().get(key)
    return key if image is None else image.decode_role


def resolve_info_topics(reader: LogReader, mapping: TopicMapping, resolved: dict[str, tuple[str, str]],
                        topics: dict[str, TopicInfo] | None = None) -> dict[str, tuple[str, str]]:
    """Camera key -> (CameraInfo topic, msgtype) for each resolved camera whose info topic the log has.

    An info topic missing from the log is no error (the camera gets no intrinsics); one of another type, or
    one the reader cannot decode, raises UnknownMessageTypeError naming file and topic.
    """
    topics = reader.topics() if topics is None else topics
    unreadable = reader.unreadable_topics()
    where = ", ".join(str(p) for p in reader.paths)
    out: dict[str, tuple[str, str]] = {}
    for key, image in mapping.image_sources().items():
        if key not in resolved or image.info is None or image.info not in topics:
            continue
        if image.info in unreadable:
            raise UnknownMessageTypeError(
                f"{where}: topic {image.info} (the CameraInfo of {image.feature}) cannot be decoded: "
                f"{unreadable[image.info]}. Fix the definition when recording, or remove info from the mapping."
            )
        msgtype = topics[image.info].msgtype
        try:
            camera_info_decoder(msgtype)
        except UnknownMessageTypeError as exc:
            raise UnknownMessageTypeError(f"{where}: topic {image.info}: {exc}") from exc
        out[key] = (image.info, msgtype)
    return out


def skipped_topics(reader: LogReader, resolved: dict[str, tuple[str, str]],
                   info_topics: dict[str, tuple[str, str]] | None = None) -> dict[str, str]:
    """Topic -> why it cannot be decoded, for every such topic no role uses (they are never read)."""
    used = {topic for topic, _t in resolved.values()} | {t for t, _m in (info_topics or {}).values()}
    return {t: why for t, why in sorted(reader.unreadable_topics().items()) if t not in used}


def _header_stamp(decoded: Any) -> int | None:
    """The header stamp of a decoded record or raw message, None when the type has no header."""
    if hasattr(decoded, "stamp_ns"):
        return None if decoded.stamp_ns is None else int(decoded.stamp_ns)
    if hasattr(decoded, "header"):
        return int(stamp_ns(decoded.header))
    return None


def _check_camera_info(plan: RolePlan, info: CameraInfoSample, where: str) -> None:
    """Keep the first CameraInfo of a camera; a later one with other calibration is a CorruptLogError."""
    first = plan.camera_info
    if first is None:
        plan.camera_info = info
        return
    if info.calibration() != first.calibration():
        names = ("width", "height", "distortion_model", "K", "D", "P")
        changed = [n for n, a, b in zip(names, first.calibration(), info.calibration(), strict=True) if a != b]
        raise CorruptLogError(
            f"{where}: the camera's calibration changed within the log ({', '.join(changed)} differ from the "
            "first CameraInfo on this topic); one dataset feature has one calibration, so split the log there "
            "or remove info from the mapping"
        )


def _check_info_size(plan: RolePlan, where: str) -> None:
    """A CameraInfo must describe images of the size the camera's topic carries."""
    info = plan.camera_info
    if info is None or plan.image_shape is None:
        return
    h, w = plan.image_shape[:2]
    if (info.width, info.height) != (w, h):
        raise CorruptLogError(
            f"{where}: topic {plan.info_topic} at {format_time_ns(info.stamp_ns)}: CameraInfo is "
            f"{info.width}x{info.height} but the images on {plan.topic} are {w}x{h}; map the CameraInfo of "
            "these images (for rectified images, the rectified camera's info)"
        )


def read_samples(reader: LogReader, resolved: dict[str, tuple[str, str]], mapping: TopicMapping,
                 on_message: Callable[[int], None] | None = None,
                 info_topics: dict[str, tuple[str, str]] | None = None) -> Samples:
    """Pass 1: decode every non-image message, the stamps of image messages and the cameras' CameraInfo, then
    choose each role's clock.

    Returns role plans with sorted streams on the chosen clocks (travdata.io.convert.clock), all message times on
    those clocks (for silence detection), the message count and the clock choice. A mapped topic that holds no
    message is an error for a required role and leaves an optional role out. `info_topics` (from
    resolve_info_topics) gives each camera's CameraInfo topic: the first message is kept (RolePlan.camera_info),
    a change of calibration within the log or a size other than the images' is a CorruptLogError.
    """
    images = mapping.image_sources()
    info_topics = info_topics or {}
    topic_role = {topic: role for role, (topic, _t) in resolved.items()}
    info_role = {topic: key for key, (topic, _t) in info_topics.items()}
    decoders = {role: decoder_for(_decode_role(mapping, role), msgtype)
                for role, (_topic, msgtype) in resolved.items()}
    log_times: dict[str, list[int]] = {r: [] for r in resolved}
    header_times: dict[str, list[int]] = {r: [] for r in resolved}
    has_header: dict[str, bool] = dict.fromkeys(resolved, True)
    values: dict[str, dict[str, list[np.ndarray]]] = {r: {} for r in resolved}
    firsts: dict[str, Any] = {}  # role -> the first record on its topic (extraction keeps its component order)
    plans = {role: RolePlan(role, topic, msgtype, image=images.get(role),
                            info_topic=info_topics.get(role, (None,))[0])
             for role, (topic, msgtype) in resolved.items()}
    count = 0
    for msg in reader.messages([*topic_role, *info_role]):
        count += 1
        if on_message is not None and count % 256 == 0:
            on_message(256)
        where = f"{msg.source}: topic {msg.topic} at {format_time_ns(msg.log_time_ns)}"
        if msg.topic in info_role:
            try:
                info = camera_info_decoder(info_topics[info_role[msg.topic]][1])(msg.decode())
            except DecodeError as exc:
                raise CorruptLogError(f"{where}: {exc}") from exc
            _check_camera_info(plans[info_role[msg.topic]], info, where)
            continue
        role = topic_role[msg.topic]
        obj = msg.decode()
        try:
            if plans[role].image is not None:
                if plans[role].image_shape is None:
                    image = decoders[role](obj)
                    plans[role].image_shape = tuple(image.shape)
                sample = obj
            else:
                sample = decoders[role](obj)
            stamp = _header_stamp(sample)
        except DecodeError as exc:
            raise CorruptLogError(f"{where}: {exc}") from exc
        log_times[role].append(msg.log_time_ns)
        if stamp is None:
            has_header[role] = False
        else:
            header_times[role].append(stamp)
        if plans[role].image is not None:
            continue
        spec = ROLES[role]
        if role not in firsts:
            firsts[role] = sample
            if spec.named:
                plans[role].joint_names = tuple(sample.names)
        row = spec.extract(sample, firsts[role], where)
        for key, v in row.items():
            values[role].setdefault(key, []).append(v)
    if on_message is not None:
        on_message(count % 256)
    if count == 0:
        raise CorruptLogError(
            f"{', '.join(str(p) for p in reader.paths)}: the log holds no messages on the mapped topics "
            f"({', '.join(topic_role)}); is it empty?"
        )
    where = ", ".join(str(p) for p in reader.paths)
    active = mapping.active_sources()
    for plan in plans.values():
        _check_info_size(plan, where)
    for role in [r for r in resolved if not log_times[r]]:  # listed in the log's index, but never published
        if active[role].required:
            raise MissingTopicError(
                f"{where}: topic {plans[role].topic} (mapped to {role}, required) holds no messages; map another "
                "topic with --mapping FILE, or check the recording"
            )
        del plans[role]
    raw = {
        role: RoleTimes(plans[role].topic, np.array(log_times[role], dtype=np.int64),
                        np.array(header_times[role], dtype=np.int64) if has_header[role] else None)
        for role in plans
    }
    clocks = choose_clocks(raw, mapping.time_source, where)
    for role, plan in plans.items():
        stacked = {k: np.stack(v) for k, v in values[role].items()}
        plan.stream, plan.original_index = sort_stream(clocks.times_ns[role], stacked)
    all_times = np.concatenate([clocks.times_ns[r] for r in plans])
    return Samples(plans, all_times, count, clocks)


def _grid_window(plans: dict[str, RolePlan], mapping: TopicMapping, fps: float) -> FrameGrid:
    """The grid over the span every role covers: from the latest first sample to the earliest end."""
    active = mapping.active_sources()
    starts, ends, lasts = [], [], []
    for role, plan in plans.items():
        t = plan.stream.times_ns
        if t.size == 0:
            continue
        starts.append(int(t[0]))
        lasts.append(int(t[-1]))
        limit = active[role].max_staleness_s
        if mapping.interpolation(role) == "hold":
            ends.append(INF_NS if limit is None else int(t[-1]) + int(limit * NS))
        else:
            ends.append(int(t[-1]))
    if not starts:
        return FrameGrid(0, -1, fps)
    # Only hold roles without a limit: the span ends with the last message rather than never.
    end = min(ends) if min(ends) < INF_NS else max(lasts)
    return FrameGrid(max(starts), end, fps)


def _sample_role(plan: RolePlan, grid: np.ndarray, mode: str) -> np.ndarray:
    """Sample one role at the frame times `grid` by `mode` (nearest, hold, linear); fills the plan's per-frame
    arrays, returns staleness (ns)."""
    stream = plan.stream
    if mode == "nearest":
        idx, stale = sample_nearest(stream.times_ns, grid)
        plan.frame_image_ordinal = plan.original_index[np.clip(idx, 0, None)] if idx.size else idx
        return stale
    if mode == "hold":
        idx, stale = sample_hold(stream.times_ns, grid)
        plan.frame_values = {k: v[np.clip(idx, 0, None)] for k, v in stream.values.items()}
        return stale
    stale = None
    features = {f.key: f for f in ROLES[plan.role].features}
    for key, v in stream.values.items():
        out, s = sample_linear(stream.times_ns, v, grid, angular=False)
        for i in features[key].angular:
            out[:, i], _ = sample_linear(stream.times_ns, v[:, i], grid, angular=True)
        if features[key].unit_norm:
            out /= np.linalg.norm(out, axis=1, keepdims=True).clip(1e-12)
        plan.frame_values[key] = out
        stale = s
    return np.full(grid.size, INF_NS) if stale is None else stale


def _keep_only(plan: RolePlan, kept: np.ndarray) -> None:
    """Cut the plan's per-frame arrays down to the kept frames."""
    plan.frame_values = {k: v[kept] for k, v in plan.frame_values.items()}
    if plan.frame_image_ordinal is not None:
        plan.frame_image_ordinal = plan.frame_image_ordinal[kept]
    if plan.staleness_ns is not None:
        plan.staleness_ns = plan.staleness_ns[kept]


def plan_frames(samples: Samples, mapping: TopicMapping, fps: float) -> LogPlan:
    """Sample every role on the frame grid, decide which frames are kept and split them into episodes.

    Frames are built only outside silences longer than gap_s (counted under "gap > X s"); each role is then
    sampled at those frames, a frame staler than a role's limit is dropped ("<role> stale", or "<role>
    missing" for roles without a limit that have no sample yet), and runs of consecutive kept frames, split at
    silences, become episodes ("episode shorter than N frames" for runs below min_episode_frames).
    """
    plans = samples.roles
    active = mapping.active_sources()
    window = _grid_window(plans, mapping, fps)
    index, in_gaps = active_frames(window, samples.all_times_ns, int(mapping.gap_s * NS))
    grid = window.times(index)
    reasons = [f"gap > {mapping.gap_s:g} s"]
    drop_code = np.zeros(grid.size, dtype=np.int16)  # 0: kept so far, else 1 + index into reasons
    for role in (r for r in active if r in plans):
        plan = plans[role]
        stale = _sample_role(plan, grid, mapping.interpolation(role))
        plan.staleness_ns = stale
        limit = active[role].max_staleness_s
        bad = stale >= INF_NS if limit is None else stale > int(limit * NS)
        reasons.append(f"{role} stale" if limit is not None else f"{role} missing")
        drop_code[bad & (drop_code == 0)] = len(reasons)
    keep = drop_code == 0
    split = np.concatenate([[False], np.diff(index) != 1])
    runs_all = episode_runs(keep, split, 1)
    runs = [(a, b) for a, b in runs_all if b - a >= mapping.min_episode_frames]
    counts = np.bincount(drop_code, minlength=len(reasons) + 1)
    counts[1] += in_gaps
    drop_reasons = {why: int(n) for why, n in zip(reasons, counts[1:], strict=True) if n}
    short = sum(b - a for a, b in runs_all) - sum(b - a for a, b in runs)
    if short:
        drop_reasons[f"episode shorter than {mapping.min_episode_frames} frames"] = short
    kept = np.concatenate([np.arange(a, b) for a, b in runs]) if runs else np.zeros(0, dtype=np.int64)
    for plan in plans.values():
        _keep_only(plan, kept)
    lengths = np.array([b - a for a, b in runs], dtype=np.int64)
    stops = np.cumsum(lengths)
    episodes = [(int(stop - n), int(stop)) for stop, n in zip(stops, lengths, strict=True)]
    return LogPlan(plans, grid[kept], episodes, window.count, drop_reasons, samples.message_count,
                   samples.clocks)


__all__ = ["LogPlan", "RolePlan", "Samples", "plan_frames", "read_samples", "resolve_info_topics",
           "resolve_topics", "skipped_topics"]
