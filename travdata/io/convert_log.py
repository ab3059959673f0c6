"""Converting one log into one LeRobot dataset: plan the frames, decode the kept images, write episodes."""

from __future__ import annotations

import logging
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from travdata.errors import CorruptLogError
from travdata.io.convert_plan import IMAGE_ROLES, LogPlan, plan_frames, read_samples, resolve_topics
from travdata.io.dataset_features import DepthStorage, lerobot_features
from travdata.io.decode import DecodeError, decoder_for
from travdata.io.features import DEPTH, RGB
from travdata.io.mapping import TopicMapping
from travdata.io.open_log import LogFiles, open_log
from travdata.io.timefmt import format_time_ns

TASK = "navigate to the goal"


@dataclass(frozen=True)
class ConvertOptions:
    """Settings shared by every log of one conversion."""

    fps: float = 5.0
    depth: DepthStorage = field(default_factory=DepthStorage)
    task: str = TASK
    robot_type: str = "go1"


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
        n_first = sum(topic_counts[t].count for t, _ in resolved.values())
        n_second = sum(topic_counts[resolved[r][0]].count for r in IMAGE_ROLES if r in resolved)
        if total_fn is not None:
            total_fn(n_first + n_second)
        plans, all_times, count = read_samples(reader, resolved, mapping, on_message)
        plan = plan_frames(plans, all_times, mapping, options.fps, count)
        if not plan.episodes:
            reasons = ", ".join(f"{k}: {v}" for k, v in plan.drop_reasons.items()) or "the topics never overlap"
            raise CorruptLogError(
                f"{log.files[0]}: no frame survives resampling at {options.fps:g} fps ({reasons}). Loosen "
                "max_staleness_s in a --mapping file, or check the topics' rates with `travdata convert inspect`."
            )
        features = lerobot_features(plans, options.depth)
        _write_dataset(reader, plan, features, options, out_dir, repo_id, on_message)
    return LogSummary(
        log=log.name,
        files=[str(f) for f in log.files],
        format_name=reader.format_name,
        topics={role: topic for role, (topic, _t) in resolved.items()},
        messages=count,
        grid_frames=int(plan.grid_ns.size),
        frames=plan.kept_frames,
        episodes=len(plan.episodes),
        episode_start_ns=[int(plan.grid_ns[a]) for a, _ in plan.episodes],
        dropped=plan.drop_reasons,
        worst_staleness_s=plan.worst_staleness_s(),
        reordered={p.topic: p.stream.reordered for p in plans.values() if p.stream.reordered},
        duplicates={p.topic: p.stream.duplicates for p in plans.values() if p.stream.duplicates},
        features=list(features),
    )


def create_lossless_writer(dataset_cls, repo_id: str, **kwargs):
    """LeRobotDataset.create with streaming video encoding that waits for the encoder instead of dropping frames.

    LeRobot's streaming encoder is built for live recording: when its queue is full it drops the frame and
    logs a warning. Converting a log is offline, so waiting is right; travdata replaces the encoder's feed with
    a blocking one. If a future LeRobot changes those internals, it falls back to non-streaming encoding
    (images first, then video at save_episode), which is slower but equally lossless.
    """
    dataset = dataset_cls.create(repo_id, use_videos=True, streaming_encoding=True, **kwargs)
    encoder = getattr(getattr(dataset, "writer", None), "_streaming_encoder", None)
    queues = getattr(encoder, "_frame_queues", None)
    threads = getattr(encoder, "_threads", None)
    if encoder is None and not dataset.meta.video_keys:
        return dataset
    if encoder is None or not isinstance(queues, dict) or not isinstance(threads, dict):
        shutil.rmtree(kwargs["root"], ignore_errors=True)
        return dataset_cls.create(repo_id, use_videos=True, streaming_encoding=False, **kwargs)
    original_feed = encoder.feed_frame

    def blocking_feed(video_key: str, image: np.ndarray) -> None:
        frame_queue = queues.get(video_key)
        while frame_queue is not None and frame_queue.full():
            thread = threads.get(video_key)
            if thread is not None and not thread.is_alive():
                break  # let the original raise the encoder thread's error
            time.sleep(0.002)
        original_feed(video_key, image)

    encoder.feed_frame = blocking_feed
    return dataset


def depth_encoder_config(max_m: float):
    """LeRobot's depth video settings: linear 12-bit quantisation over [0, max_m], lossless HEVC, quiet x265."""
    from lerobot.configs.video import DepthEncoderConfig

    return DepthEncoderConfig(use_log=False, depth_min=0.0, depth_max=max_m,
                              extra_options={"x265-params": "lossless=1:log-level=error"})


def _write_dataset(reader, plan: LogPlan, features: dict, options: ConvertOptions, out_dir: Path,
                   repo_id: str, on_message: ProgressFn | None) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    logging.getLogger("lerobot").setLevel(logging.WARNING)
    depth_video = options.depth.fmt == "video" and DEPTH in features
    dataset = create_lossless_writer(
        LeRobotDataset, repo_id, fps=round(options.fps), features=features, root=out_dir,
        robot_type=options.robot_type,
        depth_encoder=depth_encoder_config(options.depth.max_m) if depth_video else None,
    )
    frames = _ImageFrames(reader, plan, on_message)
    numeric = [(role, key) for role, p in plan.roles.items() for key in p.frame_values if key in features]
    try:
        for start, stop in plan.episodes:
            for k in range(start, stop):
                images = frames.get(k)
                frame: dict = {"task": options.task}
                for role, key in numeric:
                    frame[key] = plan.roles[role].frame_values[key][k].astype(np.float32)
                if "color" in plan.roles:
                    frame[RGB] = images["color"]
                if "depth" in plan.roles:
                    depth = images["depth"]
                    depth = np.where(np.isfinite(depth), depth, 0.0).astype(np.float32)
                    if depth_video:
                        depth = np.clip(depth, 0.0, options.depth.max_m)
                    frame[DEPTH] = depth[..., None]
                dataset.add_frame(frame)
            dataset.save_episode()
            dropped = getattr(getattr(dataset.writer, "_streaming_encoder", None), "_dropped_frames", None) or {}
            if any(dropped.values()):
                raise CorruptLogError(f"the video encoder dropped frames {dropped}; conversion aborted")
    finally:
        dataset.finalize()


class _ImageFrames:
    """Streams the kept frames' images from the second pass, decoding each needed message once."""

    def __init__(self, reader, plan: LogPlan, on_message: ProgressFn | None) -> None:
        self._plan = plan
        self._roles = [r for r in IMAGE_ROLES if r in plan.roles]
        kept = np.zeros(plan.grid_ns.size, dtype=bool)
        for a, b in plan.episodes:
            kept[a:b] = True
        self._need: dict[str, dict[int, int]] = {}
        for role in self._roles:
            ordinals = plan.roles[role].frame_image_ordinal
            last_use: dict[int, int] = {}
            for k in np.flatnonzero(kept):
                last_use[int(ordinals[k])] = int(k)
            self._need[role] = last_use
        topics = {plan.roles[r].topic: r for r in self._roles}
        self._decoders = {r: decoder_for(r, plan.roles[r].msgtype) for r in self._roles}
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


__all__ = ["TASK", "ConvertOptions", "LogSummary", "convert_log", "depth_encoder_config"]
