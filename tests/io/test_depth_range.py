"""Depth beyond the depth video's range is counted per log and a range that fits suggested; float32 depth is exact
and is written in episodes LeRobot's writer can hold."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from convert_helpers import load, sample_log

from travdata.io import features as F
from travdata.io.convert import convert_log as convert_log_module
from travdata.io.convert.convert_log import ConvertOptions
from travdata.io.convert.convert_many import convert_logs, read_provenance
from travdata.io.convert.dataset_features import DepthStorage
from travdata.io.convert.mapping import load_mapping
from travdata.io.convert.sample_log import SampleLogSpec
from travdata.io.decode import decoder_for
from travdata.io.decode.stamps import stamp_ns
from travdata.io.logs.open_log import discover_log, group_logs, open_log

NS = 1_000_000_000
SPEC = SampleLogSpec(duration_s=2.0)
TOPIC = "/camera/depth/image_rect_raw"


def _convert(log: Path, out: Path, depth: DepthStorage):
    (summary,) = convert_logs(group_logs([log]), out, load_mapping(), ConvertOptions(depth=depth),
                              executor="inline").summaries
    return summary


def _source_depth_at_frames(log: Path, frame_ns: np.ndarray) -> np.ndarray:
    """(N, H, W) metres: the log's own depth image nearest each frame time, decoded from the log."""
    with open_log(discover_log(log)) as reader:
        msgtype = reader.topics()[TOPIC].msgtype
        decode = decoder_for("depth", msgtype)
        stamps, images = [], []
        for msg in reader.messages([TOPIC]):
            obj = msg.decode()
            stamps.append(stamp_ns(obj.header))
            images.append(decode(obj))
    stamps_arr = np.asarray(stamps)
    nearest = np.abs(stamps_arr[None, :] - frame_ns[:, None]).argmin(axis=1)
    return np.stack([np.where(np.isfinite(images[i]), images[i], 0.0) for i in nearest])


def _frame_ns(summary, dataset) -> np.ndarray:
    starts = np.asarray(summary.episode_start_ns, dtype=np.int64)
    episode = np.asarray(dataset.hf_dataset["episode_index"]).astype(int)
    index = np.asarray(dataset.hf_dataset["frame_index"]).astype(np.int64)
    return starts[episode] + index * (NS // 5)


def test_depth_beyond_the_range_is_counted_against_the_source_frames(tmp_path: Path) -> None:
    log = sample_log(tmp_path, "mcap", SPEC)
    out = tmp_path / "out"
    max_m = 1.3
    summary = _convert(log, out, DepthStorage("video", max_m))
    dataset = load(out)
    source = _source_depth_at_frames(log, _frame_ns(summary, dataset))
    over = source > max_m
    assert 0 < summary.depth_out_of_range_pixels == int(over.sum()) < source.size
    assert summary.depth_out_of_range_frames == int(over.any(axis=(1, 2)).sum())
    assert summary.depth_max_seen_m == pytest.approx(float(source.max()), abs=1e-6)
    assert summary.suggested_depth_max_m == math.ceil(source.max() * 10) / 10 >= source.max()
    stored = np.stack([dataset[i][F.DEPTH].numpy()[0] for i in range(len(dataset))])
    step = max_m / 4095
    np.testing.assert_allclose(stored[over], max_m, atol=step)  # clipped, as the counts say
    (record,) = read_provenance(out)["logs"]
    assert record["depth_out_of_range_pixels"] == summary.depth_out_of_range_pixels
    assert record["suggested_depth_max_m"] == summary.suggested_depth_max_m


def test_depth_within_the_range_suggests_nothing(tmp_path: Path) -> None:
    log = sample_log(tmp_path, "mcap", SPEC)
    summary = _convert(log, tmp_path / "out", DepthStorage())
    assert summary.depth_out_of_range_pixels == summary.depth_out_of_range_frames == 0
    assert summary.suggested_depth_max_m is None and 1.0 < summary.depth_max_seen_m < DepthStorage().max_m


def test_float32_depth_streams_in_bounded_episodes_and_keeps_every_value(tmp_path: Path,
                                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    frame_bytes = SPEC.width * SPEC.height * 4
    monkeypatch.setattr(convert_log_module, "EPISODE_BUFFER_BYTES", 3 * frame_bytes + frame_bytes // 2)
    log = sample_log(tmp_path, "mcap", SPEC)
    out = tmp_path / "out"
    summary = _convert(log, out, DepthStorage("float32", 1.3))
    assert summary.depth_out_of_range_pixels == 0 and summary.suggested_depth_max_m is None  # nothing clipped
    parts = summary.episodes
    assert parts >= 3 and summary.episode_continues == [False] + [True] * (parts - 1)
    dataset = load(out)
    assert dataset.num_episodes == parts and dataset.num_frames == summary.frames
    lengths = np.bincount(np.asarray(dataset.hf_dataset["episode_index"]).astype(int))
    assert lengths.max() <= 3
    stored = np.stack([dataset[i][F.DEPTH].numpy() for i in range(len(dataset))])
    assert stored.shape == (summary.frames, 1, SPEC.height, SPEC.width)  # as the depth video loads
    np.testing.assert_array_equal(stored[:, 0], _source_depth_at_frames(log, _frame_ns(summary, dataset)))
