"""Frame planning is sparse: memory follows the messages and kept frames, never the time span of a log."""

from __future__ import annotations

import dataclasses
import tracemalloc
from pathlib import Path

import numpy as np
import pytest
from convert_helpers import convert, load, sample_log
from mcap.reader import make_reader
from mcap.writer import Writer as McapWriter

from travdata.errors import MissingTopicError
from travdata.io.convert.convert_plan import plan_frames, read_samples, resolve_topics
from travdata.io.convert.mapping import load_mapping
from travdata.io.convert.resample import NS, FrameGrid, active_frames, frame_grid, silence_mask
from travdata.io.convert.sample_log import T0_NS, SampleLogSpec
from travdata.io.logs.open_log import discover_log, open_log

SPEC = SampleLogSpec(duration_s=3.0)
SPLIT_S = 1.5
WEEK_S = 7 * 24 * 3600


@pytest.mark.parametrize("fps", [1.0, 5.0, 7.0, 30.0])
def test_frame_grid_counts_match_the_materialised_grid(fps: float) -> None:
    grid = FrameGrid(123_456_789, 123_456_789 + 10 * NS + 3, fps)
    dense = frame_grid(grid.start_ns, grid.end_ns, fps)
    assert grid.count == dense.size
    probes = np.concatenate([dense, dense - 1, dense + 1, [grid.start_ns - 5, grid.end_ns + 5]])
    np.testing.assert_array_equal(grid.count_at_or_before(probes), np.searchsorted(dense, probes, side="right"))


@pytest.mark.parametrize("seed", range(6))
def test_active_frames_are_the_frames_outside_silences(seed: int) -> None:
    rng = np.random.default_rng(seed)
    times = np.sort(rng.choice(20 * NS, size=40, replace=False)) + 5 * NS
    gap_ns = int(rng.uniform(0.3, 1.5) * NS)
    grid = FrameGrid(int(times[0]) + int(rng.integers(0, NS)), int(times[-1]), float(rng.choice([3.0, 5.0, 11.0])))
    dense = frame_grid(grid.start_ns, grid.end_ns, grid.fps)
    silent = silence_mask(times, dense, gap_ns)
    index, in_gaps = active_frames(grid, times, gap_ns)
    np.testing.assert_array_equal(index, np.flatnonzero(~silent))
    assert in_gaps == int(silent.sum())


def test_a_gap_of_a_billion_frames_is_counted_not_built() -> None:
    times = np.array([0, NS // 2, NS, NS + 10**17, NS + 10**17 + NS // 2]) + T0_NS
    grid = FrameGrid(int(times[0]), int(times[-1]), 5.0)
    index, in_gaps = active_frames(grid, times, NS)
    assert index.size == 6 + 3 and in_gaps == grid.count - 9 > 10**8  # 0 .. 1 s, then 1e8 s + 1 s .. + 1.4 s


def _shift_header(message: object, shift_ns: int) -> object:
    stamp = message.header.stamp
    total = stamp.sec * NS + stamp.nanosec + shift_ns
    new_stamp = type(stamp)(sec=total // NS, nanosec=total % NS)
    return dataclasses.replace(message, header=dataclasses.replace(message.header, stamp=new_stamp))


def _log_with_gap(tmp: Path, gap_s: float) -> Path:
    """The sample log (mcap) with every message from SPLIT_S on moved `gap_s` later, header stamps included."""
    split_ns = T0_NS + int(SPLIT_S * NS)
    shift_ns = int(gap_s * NS)

    def later(topic: str, log_time_ns: int, message: object) -> object:
        late = log_time_ns >= split_ns
        return _shift_header(message, shift_ns) if late and hasattr(message, "header") else message

    return _rewrite(sample_log(tmp, "mcap", SPEC, name="src", edit=later), tmp / "gap.mcap",
                    lambda t: t + (shift_ns if t >= split_ns else 0))


def _rewrite(src: Path, dst: Path, log_time=lambda t: t, silent_topic: str | None = None) -> Path:
    """`src` copied with mcap's Writer, log times mapped by `log_time`; `silent_topic` keeps its channel (so the
    log's index lists it) but loses every message."""
    with src.open("rb") as stream, dst.open("wb") as out:
        reader = make_reader(stream)
        writer = McapWriter(out)
        writer.start(profile=reader.get_header().profile, library="travdata tests")
        summary = reader.get_summary()
        schema_ids = {sid: writer.register_schema(sc.name, sc.encoding, sc.data) for sid, sc in summary.schemas.items()}
        channel_ids = {cid: writer.register_channel(ch.topic, ch.message_encoding, schema_ids[ch.schema_id],
                                                    ch.metadata)
                       for cid, ch in summary.channels.items()}
        for _schema, channel, message in reader.iter_messages(log_time_order=True):
            if channel.topic != silent_topic:
                t = log_time(message.log_time)
                writer.add_message(channel_ids[channel.id], t, message.data, t)
        writer.finish()
    return dst


def _plan(log: Path, fps: float = 5.0):
    mapping = load_mapping()
    with open_log(discover_log(log)) as reader:
        resolved = resolve_topics(reader, mapping)
        samples = read_samples(reader, resolved, mapping)
        tracemalloc.start()
        try:
            plan = plan_frames(samples, mapping, fps)
            _current, peak = tracemalloc.get_traced_memory()
        finally:
            tracemalloc.stop()
    return plan, peak


@pytest.mark.parametrize("gap_s", [1e8, WEEK_S])
def test_a_long_gap_splits_the_log_and_costs_nothing(tmp_path: Path, gap_s: float) -> None:
    plan, peak_bytes = _plan(_log_with_gap(tmp_path, gap_s))
    assert len(plan.episodes) == 2
    kept = plan.kept_frames
    assert 0 < kept <= SPEC.duration_s * 5 + 2
    assert plan.frame_ns.shape == (kept,)
    for role in plan.roles.values():
        assert all(v.shape[0] == kept for v in role.frame_values.values()), role.role
        assert role.staleness_ns.shape == (kept,)
        if role.frame_image_ordinal is not None:
            assert role.frame_image_ordinal.shape == (kept,)
    # Every grid frame is kept or dropped for a reason; the gap's frames are counted, never built.
    assert plan.grid_frames > gap_s * 5
    assert kept + sum(plan.drop_reasons.values()) == plan.grid_frames
    assert plan.drop_reasons["gap > 1 s"] > gap_s * 5 - 10
    assert peak_bytes < 8 * 2**20  # the dense grid alone would be grid_frames * 8 bytes (> 4 GB at 1e8 s)


def test_a_log_with_a_week_long_gap_converts_into_two_episodes(tmp_path: Path) -> None:
    out = tmp_path / "out"
    result = convert([_log_with_gap(tmp_path, WEEK_S)], out)
    (summary,) = result.summaries
    assert summary.episodes == 2 and summary.episode_continues == [False, False]
    start_a, start_b = summary.episode_start_ns
    assert start_b - start_a > WEEK_S * NS
    dataset = load(out)
    assert dataset.num_episodes == 2 and dataset.num_frames == summary.frames


def test_plan_of_a_normal_log_keeps_every_frame_of_its_span(tmp_path: Path) -> None:
    plan, _peak = _plan(sample_log(tmp_path, "mcap", SPEC))
    assert len(plan.episodes) == 1
    assert plan.kept_frames + sum(plan.drop_reasons.values()) == plan.grid_frames
    np.testing.assert_array_equal(np.diff(plan.frame_ns), NS // 5)


def test_an_optional_topic_without_messages_is_left_out(tmp_path: Path) -> None:
    log = _rewrite(sample_log(tmp_path, "mcap", SPEC, name="src"), tmp_path / "log.mcap",
                   silent_topic="/ground_truth")
    (summary,) = convert([log], tmp_path / "out").summaries
    assert "ground_truth" not in summary.topics and summary.frames > 0
    assert not any(f.startswith("ground_truth.") for f in summary.features)


def test_a_required_topic_without_messages_is_named(tmp_path: Path) -> None:
    log = _rewrite(sample_log(tmp_path, "mcap", SPEC, name="src"), tmp_path / "log.mcap", silent_topic="/odom")
    with pytest.raises(MissingTopicError) as err:
        convert([log], tmp_path / "out")
    assert str(log) in str(err.value) and "/odom" in str(err.value) and "no messages" in str(err.value)
