"""Writing a new LeRobot dataset frame by frame: LeRobot's writer with travdata's adjustments of its internals.

`create_writer` is what the converter calls. Behind it, `create_lossless_writer` makes LeRobot's streaming
video encoder wait for the encoder instead of dropping frames, and `depth_encoder_config` fixes the depth
video's codec settings; `dropped_frames` reads the count LeRobot's encoder keeps of frames it dropped. These
are the places where travdata reaches into LeRobot's writer, kept together so a LeRobot upgrade is checked here.
"""

from __future__ import annotations

import logging
import shutil
import time
from pathlib import Path

import numpy as np

ENCODER_QUEUE_FRAMES = 4
"""Frames queued per video stream for LeRobot's streaming encoder (its default, 30, is a second of live
recording; converting waits for the encoder instead, so a few frames keep it busy at less memory)."""


def create_writer(root: Path, repo_id: str, fps: int, features: dict[str, dict], robot_type: str,
                  depth_max_m: float | None = None, queue_frames: int = ENCODER_QUEUE_FRAMES):
    """A LeRobotDataset writing a new dataset at `root` (which must not exist), videos encoded as frames arrive.

    Args:
        root: the dataset folder to create.
        repo_id: the repo id LeRobot records (offline it names nothing).
        fps: frames per second (LeRobot stores a whole number).
        features: LeRobot's feature table for `LeRobotDataset.create`.
        robot_type: recorded in meta/info.json.
        depth_max_m: the depth video's range [0, depth_max_m] m (travdata's lossless 12-bit depth video); None
            when the dataset has no depth video.
        queue_frames: frames queued per video stream before `add_frame` waits for the encoder.

    Never drops a frame (see `create_lossless_writer`); call `dropped_frames` after each episode to be sure.
    """
    from lerobot.datasets.lerobot_dataset import LeRobotDataset  # heavy (torch): only when a dataset is written

    logging.getLogger("lerobot").setLevel(logging.WARNING)
    return create_lossless_writer(
        LeRobotDataset, repo_id, fps=fps, features=features, root=root, robot_type=robot_type,
        encoder_queue_maxsize=queue_frames,
        depth_encoder=depth_encoder_config(depth_max_m) if depth_max_m is not None else None,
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


def dropped_frames(dataset) -> dict[str, int]:
    """Video key -> frames LeRobot's streaming encoder dropped so far (empty without a streaming encoder)."""
    dropped = getattr(getattr(dataset.writer, "_streaming_encoder", None), "_dropped_frames", None) or {}
    return {key: int(count) for key, count in dropped.items() if count}


X265_DEPTH_PARAMS = "lossless=1:log-level=error:rc-lookahead=5:bframes=0:open-gop=0"
"""x265's settings for depth video (see depth_encoder_config)."""


def depth_encoder_config(max_m: float):
    """LeRobot's depth video settings: linear 12-bit quantisation over [0, max_m], lossless HEVC, quiet x265.

    x265 looks 5 frames ahead instead of 20: lossless coding has no rate control to plan, and at 640x480 that
    saves about 55 MB of encoder memory (bench/convert_memory.py). No B-frames: with them a video starts at a
    negative decode time, and LeRobot's video concatenation (aggregate_datasets, used to merge logs and by
    merge_datasets) then writes decode times that run backwards whenever the file before ends on a short
    episode, which the MP4 muxer refuses ("non monotonically increasing dts"); tests/io/test_lerobot_tools.py.

    Closed GOPs (`open-gop=0`): with x265's default open GOP, an episode that one writer starts between key frames
    (a log with gaps, or a long run split into episodes) lost its first frames in LeRobot's decoder (seek to
    the key frame before, then decode: FrameTimestampError); tests/io/test_dataset_reader.py.
    """
    from lerobot.configs.video import DepthEncoderConfig  # heavy: LeRobot's config pulls in torch

    return DepthEncoderConfig(use_log=False, depth_min=0.0, depth_max=max_m,
                              extra_options={"x265-params": X265_DEPTH_PARAMS})


__all__ = ["ENCODER_QUEUE_FRAMES", "create_lossless_writer", "create_writer", "depth_encoder_config",
           "dropped_frames"]
