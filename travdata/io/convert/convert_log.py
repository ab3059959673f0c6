"""Converting one log into one LeRobot dataset: plan the frames, decode the kept images, write episodes."""

from __future__ import annotations

import itertools
import math
import numbers
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from travdata.errors import ConfigError, CorruptLogError, FeatureSpecError, TravdataError
from travdata.io.convert.convert_plan import (
    LogPlan,
    plan_frames,
    read_samples,
    resolve_info_topics,
    resolve_topics,
    skipped_topics,
)
from travdata.io.convert.dataset_features import (
    DepthStorage,
    buffered_bytes_per_frame,
    image_plans,
    lerobot_features,
    state_layout,
    state_vector,
    video_size_problems,
)
from travdata.io.convert.mapping import TopicMapping
from travdata.io.dataset.writer import create_writer, dropped_frames
from travdata.io.decode import DecodeError, decoder_for
from travdata.io.features import STATE
from travdata.io.logs.open_log import LogFiles, open_log
from travdata.io.timefmt import format_time_ns

TASK = "navigate to the goal"
MAX_FPS = 240
"""Highest frame rate a converted dataset can have: LeRobot's colour video codec (SVT-AV1) refuses more."""
EPISODE_BUFFER_BYTES = 32 * 2**20
"""Bytes of buffered features (dataset_features.buffered_bytes_per_frame) one LeRobot episode may hold.

LeRobot's writer keeps an episode's array and image features in memory until `save_episode`, then builds its
table with several transient copies (about 4.5 times the raw bytes for float32 depth images, measured with
bench/convert_memory.py), so a long run of float32 depth at 640x480 (1.2 MB a frame) would grow without
bound. Runs longer than this budget are written as consecutive episodes of equal length
(LogSummary.episode_continues marks them); with the depth video only small vectors are buffered, so the
budget is about 160000 frames."""


@dataclass(frozen=True)
class ConvertOptions:
    """Settings shared by every log of one conversion, checked when built (ConfigError)."""

    fps: float = 5.0
    """Output frame rate, a whole number from 1 to MAX_FPS: LeRobot stores fps as an integer (info.json,
    timestamps frame_index / fps, the video time base), so a fractional rate could not be stored as sampled."""
    depth: DepthStorage = field(default_factory=DepthStorage)
    task: str = TASK
    robot_type: str = "go1"

    def __post_init__(self) -> None:
        fps = self.fps
        if isinstance(fps, bool) or not isinstance(fps, numbers.Real) or not math.isfinite(fps) or fps <= 0:
            raise ConfigError(f"fps must be a finite number above 0, not {fps!r}")
        if fps != int(fps):
            raise ConfigError(
                f"fps must be a whole number of frames per second (LeRobot stores fps as an integer), not {fps:g}; "
                f"use {max(1, math.floor(fps))} or {math.ceil(fps)}"
            )
        if fps > MAX_FPS:
            raise ConfigError(f"fps {fps:g} is above {MAX_FPS}, the most LeRobot's colour video codec (SVT-AV1) "
                              "accepts; resample to a lower --fps")
        if not isinstance(self.depth, DepthStorage):
            raise ConfigError(f"depth must be a DepthStorage, not {type(self.depth).__name__}")


@dataclass
class LogSummary:
    """What one log contributed, for the summary table and the dataset's metadata."""

    log: str
    files: list[str]
    format_name: str
    topics: dict[str, str]
    messages: int
    grid_frames: int
    frames: int
    episodes: int
    episode_start_ns: list[int]
    dropped: dict[str, int]
    worst_staleness_s: dict[str, float]
    reordered: dict[str, int]
    duplicates: dict[str, int]
    features: list[str] = field(default_factory=list)
    episode_continues: list[bool] = field(default_factory=list)
    """Per episode: True when it continues the previous one without a gap (a run longer than LeRobot's
    writer can hold in memory, split; see EPISODE_BUFFER_BYTES)."""
    depth_out_of_range_pixels: int = 0
    """Pixels beyond the depth video's range [0, max_m] in kept frames, stored clipped to max_m."""
    depth_out_of_range_frames: int = 0
    """Kept frames with at least one such pixel."""
    depth_max_seen_m: float | None = None
    """Largest finite depth in kept frames, metres (None without depth)."""
    suggested_depth_max_m: float | None = None
    """A --depth-max-m that fits every kept frame (the largest depth rounded up to 10 cm); None if none clipped."""
    clock_by_role: dict[str, str] = field(default_factory=dict)
    """Role -> 'header', 'log' or 'log+offset' (log time shifted onto the header clock); travdata.io.convert.clock."""
    clock_notes: list[str] = field(default_factory=list)
    """Plain-text notes on the clocks (zero stamps, shifted topics)."""
    skipped_topics: dict[str, str] = field(default_factory=dict)
    """Unmapped topics that cannot be decoded -> why; never read."""
    state_layout: dict[str, list[int]] = field(default_factory=dict)
    """observation.state's layout: source feature -> [start, stop) (dataset_features.STATE_SOURCES order);
    empty when the log has none of the sources and no observation.state is written."""
    state_filled_frames: dict[str, int] = field(default_factory=dict)
    """Source feature -> kept frames where it was not provided (NaN) and observation.state holds 0 instead."""
    camera_info: dict[str, dict] = field(default_factory=dict)
    """Camera feature -> its intrinsics from the log's first CameraInfo (CameraInfoSample.to_dict), for the
    cameras whose info topic the log has; the same as in meta/info.json under the feature's info.camera_info."""


ProgressFn = Callable[[int], None]


def convert_log(log: LogFiles, mapping: TopicMapping, options: ConvertOptions, out_dir: Path,
                repo_id: str, on_message: ProgressFn | None = None,
                total_fn: Callable[[int], None] | None = None) -> LogSummary:
    """Write `log` as a LeRobot dataset at `out_dir` (which must not exist); return its summary.

    `total_fn` receives the number of messages both passes will read, `on_message` the progress.
    """
    with open_log(log) as reader:
        topic_counts = reader.topics()
        resolved = resolve_topics(reader, mapping, topic_counts)
        info_topics = resolve_info_topics(reader, mapping, resolved, topic_counts)
        skipped = skipped_topics(reader, resolved, info_topics)
        n_first = sum(topic_counts[t].count for t, _ in [*resolved.values(), *info_topics.values()])
        n_second = sum(topic_counts[resolved[r][0]].count for r in mapping.image_sources() if r in resolved)
        if total_fn is not None:
            total_fn(n_first + n_second)
        samples = read_samples(reader, resolved, mapping, on_message, info_topics)
        plan = plan_frames(samples, mapping, options.fps)
        if not plan.episodes:
            reasons = ", ".join(f"{k}: {v}" for k, v in plan.drop_reasons.items()) or "the topics never overlap"
            clocks = "; ".join(f"{r}: {c}" for r, c in plan.clocks.clock_by_role.items())
            raise CorruptLogError(
                f"{log.files[0]}: no frame survives resampling at {options.fps:g} fps ({reasons}; clocks {clocks}). "
                "Loosen max_staleness_s in a --mapping file, or check the topics' rates with `travdata convert "
                "inspect`."
            )
        features = lerobot_features(samples.roles, options.depth)
        problems = video_size_problems(samples.roles, features)
        if problems:
            raise FeatureSpecError(f"{log.files[0]}: {'; '.join(problems)}")
        episodes = split_for_writer(plan.episodes, buffered_bytes_per_frame(features), EPISODE_BUFFER_BYTES)
        depth = _write_dataset(reader, plan, episodes, features, options, out_dir, repo_id, on_message)
    return LogSummary(
        log=log.name,
        files=[str(f) for f in log.files],
        format_name=reader.format_name,
        topics={role: p.topic for role, p in samples.roles.items()},
        messages=samples.message_count,
        grid_frames=plan.grid_frames,
        frames=plan.kept_frames,
        episodes=len(episodes),
        episode_start_ns=[int(plan.frame_ns[a]) for a, _b, _c in episodes],
        dropped=plan.drop_reasons,
        worst_staleness_s=plan.worst_staleness_s(),
        reordered={p.topic: p.stream.reordered for p in samples.roles.values() if p.stream.reordered},
        duplicates={p.topic: p.stream.duplicates for p in samples.roles.values() if p.stream.duplicates},
        features=list(features),
        episode_continues=[c for _a, _b, c in episodes],
        depth_out_of_range_pixels=depth.out_of_range_pixels,
        depth_out_of_range_frames=depth.out_of_range_frames,
        depth_max_seen_m=depth.max_seen_m,
        suggested_depth_max_m=depth.suggested_max_m(),
        clock_by_role=dict(samples.clocks.clock_by_role),
        clock_notes=list(samples.clocks.notes),
        skipped_topics=skipped,
        state_layout={k: list(v) for k, v in state_layout(features).items()},
        state_filled_frames=_state_filled_frames(plan, features),
        camera_info={p.image.feature: p.camera_info.to_dict() for p in image_plans(samples.roles).values()
                     if p.camera_info is not None},
    )


def _state_filled_frames(plan: LogPlan, features: dict[str, dict]) -> dict[str, int]:
    """Source feature -> kept frames where it holds a non-finite value (stored as 0 in observation.state)."""
    filled = {}
    for source in state_layout(features):
        values = next(p.frame_values[source] for p in plan.roles.values() if source in p.frame_values)
        finite = np.isfinite(values.reshape(values.shape[0], -1)).all(axis=1)
        filled[source] = int(np.count_nonzero(~finite))
    return {k: v for k, v in filled.items() if v}


def split_for_writer(episodes: list[tuple[int, int]], frame_bytes: int,
                     budget_bytes: int = EPISODE_BUFFER_BYTES) -> list[tuple[int, int, bool]]:
    """Episodes as (start, stop, continues), runs too large for LeRobot's in-memory episode buffer split evenly.

    `frame_bytes` is what LeRobot's writer buffers per frame (dataset_features.buffered_bytes_per_frame).
    `continues` is True for the second and later parts of a split run.
    """
    cap = max(1, budget_bytes // frame_bytes) if frame_bytes else None
    out: list[tuple[int, int, bool]] = []
    for start, stop in episodes:
        parts = 1 if cap is None else math.ceil((stop - start) / cap)
        bounds = np.linspace(start, stop, parts + 1).round().astype(int)
        out.extend((int(a), int(b), i > 0) for i, (a, b) in enumerate(itertools.pairwise(bounds)))
    return out


@dataclass
class DepthRange:
    """Running count of depth pixels beyond the stored range, over the kept frames."""

    max_m: float
    clips: bool
    """Whether the format clips at max_m (the depth video does; float32 arrays keep every value)."""
    out_of_range_pixels: int = 0
    out_of_range_frames: int = 0
    max_seen_m: float | None = None

    def add(self, depth_m: np.ndarray) -> None:
        """Count one frame (finite values only; 0 marks invalid pixels)."""
        if depth_m.size:
            peak = float(depth_m.max())
            self.max_seen_m = peak if self.max_seen_m is None else max(self.max_seen_m, peak)
        if self.clips:
            over = int(np.count_nonzero(depth_m > self.max_m))
            self.out_of_range_pixels += over
            self.out_of_range_frames += int(over > 0)

    def suggested_max_m(self) -> float | None:
        """The largest depth seen rounded up to 10 cm, when anything was clipped."""
        if not self.out_of_range_pixels or self.max_seen_m is None:
            return None
        suggestion = math.ceil(self.max_seen_m * 10) / 10
        return round(suggestion + 0.1, 1) if suggestion < self.max_seen_m else suggestion


def _write_dataset(reader, plan: LogPlan, episodes: list[tuple[int, int, bool]], features: dict,
                   options: ConvertOptions, out_dir: Path, repo_id: str, on_message: ProgressFn | None) -> DepthRange:
    depth_video = options.depth.fmt == "video" and any(
        p.image.kind == "depth" for p in image_plans(plan.roles).values())
    dataset = create_writer(out_dir, repo_id, int(options.fps), features, options.robot_type,
                            depth_max_m=options.depth.max_m if depth_video else None)
    depth_range = DepthRange(options.depth.max_m, clips=depth_video)
    frames = _ImageFrames(reader, plan, on_message)
    numeric = [(role, key) for role, p in plan.roles.items() for key in p.frame_values if key in features]
    try:
        _write_episodes(dataset, frames, plan, episodes, numeric, options, depth_range, depth_video,
                        state_layout(features))
    except RuntimeError as exc:
        if "Encoder thread" not in str(exc):  # how LeRobot's streaming encoder reports its thread's failure
            raise
        where = ", ".join(str(p) for p in reader.paths)
        raise TravdataError(f"{where}: LeRobot's video encoder failed: {exc}") from exc
    finally:
        dataset.finalize()
    return depth_range


def _write_episodes(dataset, frames: _ImageFrames, plan: LogPlan, episodes: list[tuple[int, int, bool]],
                    numeric: list[tuple[str, str]], options: ConvertOptions, depth_range: DepthRange,
                    depth_video: bool, layout: dict[str, tuple[int, int]]) -> None:
    for start, stop, _continues in episodes:
        for k in range(start, stop):
            images = frames.get(k)
            frame: dict = {"task": options.task}
            for role, key in numeric:
                frame[key] = plan.roles[role].frame_values[key][k].astype(np.float32)
            if layout:
                frame[STATE] = state_vector(frame, layout)
            for key, image in images.items():
                source = plan.roles[key].image
                if source.kind == "rgb":
                    frame[source.feature] = image
                    continue
                depth = np.where(np.isfinite(image), image, 0.0).astype(np.float32)
                depth_range.add(depth)
                if depth_video:
                    depth = np.clip(depth, 0.0, options.depth.max_m)
                frame[source.feature] = depth[..., None]
            dataset.add_frame(frame)
        dataset.save_episode()
        dropped = dropped_frames(dataset)
        if dropped:
            raise CorruptLogError(f"the video encoder dropped frames {dropped}; conversion aborted")


class _ImageFrames:
    """Streams the kept frames' images from the second pass, decoding each needed message once."""

    def __init__(self, reader, plan: LogPlan, on_message: ProgressFn | None) -> None:
        self._plan = plan
        self._roles = list(image_plans(plan.roles))
        self._need: dict[str, dict[int, int]] = {}
        for role in self._roles:
            ordinals = np.asarray(plan.roles[role].frame_image_ordinal, dtype=np.int64)
            # Last kept frame that uses each message: its image can be released after that frame.
            reverse_unique, reverse_first = np.unique(ordinals[::-1], return_index=True)
            last = ordinals.size - 1 - reverse_first
            self._need[role] = dict(zip(reverse_unique.tolist(), last.tolist(), strict=True))
        topics = {plan.roles[r].topic: r for r in self._roles}
        self._decoders = {r: decoder_for(plan.roles[r].image.decode_role, plan.roles[r].msgtype) for r in self._roles}
        self._iter = reader.messages(list(topics)) if topics else iter(())
        self._topic_role = topics
        self._ordinal = dict.fromkeys(self._roles, -1)
        self._cache: dict[str, dict[int, np.ndarray]] = {r: {} for r in self._roles}
        self._on_message = on_message
        self._count = 0

    def get(self, k: int) -> dict[str, np.ndarray]:
        """Images of frame k (frames must be asked for in increasing order)."""
        out = {}
        for role in self._roles:
            want = int(self._plan.roles[role].frame_image_ordinal[k])
            while want not in self._cache[role]:
                self._advance()
            out[role] = self._cache[role][want]
            if self._need[role].get(want) == k:
                del self._cache[role][want]
        return out

    def _advance(self) -> None:
        try:
            msg = next(self._iter)
        except StopIteration:
            raise CorruptLogError("image stream ended before all planned frames were read (log changed?)") from None
        self._count += 1
        if self._on_message is not None and self._count % 64 == 0:
            self._on_message(64)
        role = self._topic_role[msg.topic]
        self._ordinal[role] += 1
        ordinal = self._ordinal[role]
        if ordinal not in self._need[role]:
            return
        try:
            image = self._decoders[role](msg.decode())
        except DecodeError as exc:
            where = f"{msg.source}: topic {msg.topic} at {format_time_ns(msg.log_time_ns)}"
            raise CorruptLogError(f"{where}: {exc}") from exc
        expected = self._plan.roles[role].image_shape
        if tuple(image.shape) != expected:
            raise CorruptLogError(
                f"{msg.source}: topic {msg.topic} at {format_time_ns(msg.log_time_ns)}: image is "
                f"{image.shape[1]}x{image.shape[0]} but the first image on this topic was {expected[1]}x{expected[0]}"
            )
        self._cache[role][ordinal] = image


__all__ = ["EPISODE_BUFFER_BYTES", "MAX_FPS", "TASK", "ConvertOptions", "DepthRange", "LogSummary", "convert_log",
           "split_for_writer"]
