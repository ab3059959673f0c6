"""T averaged over past frames: causal, per episode, and carried by the estimator file."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from label_builders import synthetic_frames, value_estimator

from travdata.errors import EstimatorError
from travdata.label.compose import TrackSpec
from travdata.label.cost_window import causal_window_mean, window_frames
from travdata.label.estimator_file import EstimatorFile, load_estimator
from travdata.label.estimators import TrackingEstimator, WindowedCost, make_estimator


def _naive_window_mean(values, episode, frames):
    out = []
    for i in range(len(values)):
        window = [values[i]]
        j = i
        while len(window) < frames and j > 0 and episode[j - 1] == episode[i]:
            j -= 1
            window.append(values[j])
        out.append(np.mean(window))
    return np.array(out)


@pytest.mark.parametrize("frames", [1, 2, 3, 7])
def test_window_mean_uses_only_the_frame_and_those_before_it_in_its_episode(frames):
    rng = np.random.default_rng(3)
    values = rng.normal(size=40)
    episode = np.repeat([0, 1, 2, 3], [5, 1, 20, 14])
    got = causal_window_mean(values, episode, frames)
    np.testing.assert_allclose(got, _naive_window_mean(values, episode, frames), rtol=1e-12, atol=1e-12)
    # causal: changing a later frame leaves every earlier one alone
    later = values.copy()
    later[30] += 100.0
    np.testing.assert_array_equal(causal_window_mean(later, episode, frames)[:30], got[:30])


def test_an_episodes_first_frame_is_its_own_cost():
    values = np.array([1.0, 3.0, 10.0, 20.0])
    got = causal_window_mean(values, np.array([0, 0, 1, 1]), 2)
    np.testing.assert_allclose(got, [1.0, 2.0, 10.0, 15.0])


@pytest.mark.parametrize(("window_s", "fps", "frames"), [(0.0, 5.0, 1), (0.4, 5.0, 2), (0.4, 50.0, 20), (0.05, 5.0, 1)])
def test_window_frames_rounds_seconds_to_frames(window_s, fps, frames):
    assert window_frames(window_s, fps) == frames


@pytest.mark.parametrize(("window_s", "fps"), [(-0.1, 5.0), (float("nan"), 5.0), (0.4, 0.0)])
def test_bad_windows_are_refused(window_s, fps):
    with pytest.raises(EstimatorError, match="window"):
        window_frames(window_s, fps)


def test_a_windowed_estimator_averages_t_and_keeps_its_parts_per_frame():
    n = 12
    cols = synthetic_frames(n, np.random.default_rng(0), np.arange(n) >= n // 2)
    episode = np.repeat([0, 1], [5, 7])
    plain = TrackingEstimator(TrackSpec()).estimate(cols, episode, 5.0)
    windowed = WindowedCost(TrackingEstimator(TrackSpec()), 0.4).estimate(cols, episode, 5.0)
    np.testing.assert_allclose(windowed.cost, _naive_window_mean(plain.cost, episode, 2), rtol=1e-12)
    np.testing.assert_array_equal(windowed.track, plain.track)
    np.testing.assert_array_equal(windowed.extra["cost_per_frame"], plain.cost)
    assert not np.allclose(windowed.cost, plain.cost)  # the data vary, so the window changes T


def test_the_file_carries_its_window_and_make_estimator_applies_it(tmp_path):
    est = dataclasses.replace(value_estimator(), cost_window_s=0.4)
    path = tmp_path / "est.safetensors"
    est.save(path)
    loaded = load_estimator(path).estimator
    assert loaded.cost_window_s == pytest.approx(0.4)
    assert isinstance(make_estimator(loaded), WindowedCost)
    assert not isinstance(make_estimator(dataclasses.replace(loaded, cost_window_s=0.0)), WindowedCost)


def test_a_header_without_a_window_reads_as_per_frame(tmp_path):
    import json

    from safetensors import safe_open
    from safetensors.numpy import load_file

    from travdata.label.estimator_file import HEADER_KEY, estimator_from_parts

    path = tmp_path / "old.safetensors"
    dataclasses.replace(value_estimator(), cost_window_s=0.4).save(path)
    with safe_open(str(path), "numpy") as f:
        head = json.loads(f.metadata()[HEADER_KEY])
    head.pop("cost_window_s")  # files written before the window existed
    assert estimator_from_parts(head, load_file(str(path)), "old file").cost_window_s == 0.0


@pytest.mark.parametrize("window_s", [-0.2, 11.0, float("inf")])
def test_out_of_range_windows_are_refused_when_built(window_s):
    with pytest.raises(EstimatorError, match="cost_window_s"):
        EstimatorFile(method="tracking", cost_window_s=window_s)


@pytest.mark.parametrize("name", ["builtin", "builtin:tracking", "builtin:sysid"])
def test_the_shipped_estimators_average_over_one_trot_period(name):
    from travdata.sim.controller import TrotConfig

    assert load_estimator(name).estimator.cost_window_s == pytest.approx(TrotConfig().period_s)
