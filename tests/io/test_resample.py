"""Resampling primitives on hand-made streams."""

from __future__ import annotations

import numpy as np
import pytest

from travdata.io.convert.resample import (
    INF_NS,
    episode_runs,
    frame_grid,
    sample_hold,
    sample_linear,
    sample_nearest,
    silence_mask,
    sort_stream,
)

MS = 1_000_000


def test_frame_grid_includes_both_ends() -> None:
    np.testing.assert_array_equal(frame_grid(0, 1000 * MS, 5.0), np.arange(6) * 200 * MS)


def test_linear_interpolation_and_staleness() -> None:
    t = np.array([0, 100, 300]) * MS
    values, stale = sample_linear(t, np.array([0.0, 1.0, 3.0]), np.array([50, 100, 200, 400]) * MS)
    np.testing.assert_allclose(values[:3], [0.5, 1.0, 2.0])
    np.testing.assert_array_equal(stale, [50 * MS, 0, 100 * MS, INF_NS])  # no extrapolation past the end


def test_angles_interpolate_across_the_wrap() -> None:
    t = np.array([0, 100]) * MS
    values, _ = sample_linear(t, np.array([3.1, -3.1]), np.array([50]) * MS, angular=True)
    assert abs(abs(values[0]) - np.pi) < 0.01


def test_hold_takes_the_last_sample() -> None:
    idx, age = sample_hold(np.array([0, 100]) * MS, np.array([-10, 50, 150]) * MS)
    np.testing.assert_array_equal(idx, [-1, 0, 1])
    assert age[0] == INF_NS and age[2] == 50 * MS


@pytest.mark.parametrize(("frame_ms", "expected"), [(40, 0), (60, 1), (50, 0)])
def test_nearest_picks_the_closest_frame(frame_ms: int, expected: int) -> None:
    idx, _ = sample_nearest(np.array([0, 100]) * MS, np.array([frame_ms]) * MS)
    assert idx[0] == expected


def test_sort_stream_reorders_and_drops_duplicates() -> None:
    stream, kept = sort_stream(np.array([0, 20, 10, 20]) * MS, {"v": np.array([0.0, 2.0, 1.0, 3.0])})
    np.testing.assert_array_equal(stream.times_ns, np.array([0, 10, 20]) * MS)
    np.testing.assert_array_equal(stream.values["v"], [0.0, 1.0, 3.0])
    assert stream.reordered == 1 and stream.duplicates == 1
    np.testing.assert_array_equal(kept, [0, 2, 3])


def test_silence_mask_marks_frames_inside_long_gaps() -> None:
    mask = silence_mask(np.array([0, 100, 2000, 2100]) * MS, np.array([50, 500, 1500, 2050]) * MS, 1000 * MS)
    np.testing.assert_array_equal(mask, [False, True, True, False])


def test_episode_runs_split_at_dropped_frames_and_drop_short_runs() -> None:
    keep = np.array([1, 1, 1, 0, 1, 0, 1, 1], dtype=bool)
    assert episode_runs(keep, np.zeros(8, dtype=bool), 2) == [(0, 3), (6, 8)]


def test_episode_runs_also_split_where_told() -> None:
    keep = np.array([1, 1, 1, 1, 0, 1, 1], dtype=bool)
    split = np.array([0, 0, 1, 0, 0, 0, 1], dtype=bool)
    assert episode_runs(keep, split, 1) == [(0, 2), (2, 4), (5, 6), (6, 7)]
