"""The uncertainty experiment: sigma of the builtin estimator over a nominal and a pushed walk on grass."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from travdata.errors import ConfigError, EstimatorError
from travdata.eval.uncertainty import DisturbanceConfig, DisturbanceResult, disturbance_experiment, json_path

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
SHORT = {"seconds": 3.0, "disturb_at_s": 2.0, "window_s": 1.0, "push_speed_m_s": 1.5}
"""A short run: stand up and trot for 2 s, push, read the peak in the next second."""


@pytest.fixture(scope="module")
def closed_form(tmp_path_factory: pytest.TempPathFactory) -> tuple[DisturbanceResult, Path]:
    """The short run at the control rate with the closed-form sigma (no MC sampling noise), written as PNG."""
    out = tmp_path_factory.mktemp("sigma") / "sigma.png"
    config = DisturbanceConfig(**SHORT, rate_hz=50.0, inference="closed_form")
    return disturbance_experiment(config, "builtin", out), out


@pytest.mark.parametrize(("rate_hz", "frames"), [(5.0, 15), (50.0, 150)])
def test_series_have_one_value_per_read_frame(rate_hz: float, frames: int) -> None:
    result = disturbance_experiment(DisturbanceConfig(**SHORT, rate_hz=rate_hz), "builtin")
    np.testing.assert_allclose(result.time_s, np.arange(frames) / rate_hz, atol=1e-9)
    for run in (result.nominal, result.disturbed):
        for series in (run.sigma, run.cost, run.v_terrain):
            assert series.shape == (frames,) and np.isfinite(series).all()
        assert (run.sigma > 0).all()


def test_runs_agree_until_the_push_and_differ_after(closed_form: tuple[DisturbanceResult, Path]) -> None:
    result, _ = closed_form
    before = result.time_s < SHORT["disturb_at_s"]
    np.testing.assert_array_equal(result.nominal.sigma[before], result.disturbed.sigma[before])
    assert not np.allclose(result.nominal.sigma[~before], result.disturbed.sigma[~before])


def test_png_and_json_are_written(closed_form: tuple[DisturbanceResult, Path]) -> None:
    result, out = closed_form
    assert out.read_bytes()[:8] == PNG_SIGNATURE
    doc = json.loads(json_path(out).read_text())
    assert doc["rise_ratio"] == pytest.approx(result.rise_ratio)
    assert doc["nominal_rise_ratio"] == pytest.approx(result.nominal_rise_ratio)
    assert len(doc["disturbed"]["sigma"]) == len(doc["nominal"]["sigma"]) == len(doc["time_s"]) == 150
    assert doc["config"]["push_speed_m_s"] == SHORT["push_speed_m_s"]


def test_nominal_ratio_is_near_one(closed_form: tuple[DisturbanceResult, Path]) -> None:
    # closed-form sigma on steady trotting varies by ~1 % over the gait cycle (measured 1.016-1.022 peak and
    # 0.996-1.001 mean ratios for seeds 0-5), so a window's peak alone barely exceeds the mean
    result, _ = closed_form
    assert 1.0 <= result.nominal_rise_ratio < 1.1
    assert result.nominal_mean_ratio == pytest.approx(1.0, abs=0.03)


def test_push_raises_sigma_well_above_nominal(closed_form: tuple[DisturbanceResult, Path]) -> None:
    # measured on this short run at 50 Hz, closed form: 4.38 for seed 0, 2.37-7.74 for seeds 0-5
    result, _ = closed_form
    assert result.rise_ratio > 1.5 * result.nominal_rise_ratio


@pytest.mark.parametrize(
    ("changes", "fragment"),
    [
        ({"push_speed_m_s": 0.0}, "nothing disturbs"),
        ({"disturb_at_s": 3.0}, "inside the run"),
        ({"window_s": 2.0}, "runs past the end"),
        ({"friction_drop": 0.0}, "friction drop must be > 0"),
        ({"settle_s": 2.5}, "settle time"),
    ],
)
def test_bad_config_is_refused(changes: dict, fragment: str) -> None:
    with pytest.raises(ConfigError, match=fragment):
        DisturbanceConfig(**(SHORT | changes))


def test_estimator_without_sigma_is_refused(tmp_path: Path) -> None:
    with pytest.raises(EstimatorError, match="has no sigma"):
        disturbance_experiment(DisturbanceConfig(**SHORT), "builtin:tracking", tmp_path / "s.png")
    assert list(tmp_path.iterdir()) == []
