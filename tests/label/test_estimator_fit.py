"""`fit_estimator` (Algorithm 1 on the simulator) end to end on a tiny budget: it writes a usable file."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from travdata.eval.estimator_fit import SIM_FEATURES, EstimatorFitConfig, critic_obs, fit_estimator, sim_feature_table
from travdata.label.critic_spec import bind_to_features
from travdata.label.estimator_file import load_estimator
from travdata.label.mc_dropout import plain_forward
from travdata.sim.critic_input import default_spec
from travdata.sim.rollout import RolloutConfig, collect_locomotion_rollouts

TINY = {"episodes": 3, "episode_s": 2.0, "epochs": 2}


def test_value_fit_writes_an_estimator_with_its_report(tmp_path):
    out = tmp_path / "est.safetensors"
    result = fit_estimator(EstimatorFitConfig(**TINY), out)
    est = load_estimator(out)
    assert est.sha256 == result.sha256 and est.estimator.method == "value"
    assert est.estimator.v_terrain.dropout_p == 0.1
    report = est.estimator.provenance
    for key in ("v_flat", "v_terrain", "sigma", "test", "gains", "command"):
        assert key in report
    assert report["gains"]["b"] == pytest.approx(est.estimator.gains.b)
    assert np.isfinite(report["sigma"]["unseen_friction"]["ratio_to_seen_mean"])


@pytest.mark.parametrize("method", ["sysid", "tracking"])
def test_baseline_fits_write_their_method(tmp_path, method):
    out = tmp_path / f"{method}.safetensors"
    fit_estimator(EstimatorFitConfig(method=method, **TINY), out)
    assert load_estimator(out).estimator.method == method


def test_steady_state_bootstrap_makes_a_constant_reward_worth_its_infinite_sum() -> None:
    import dataclasses

    from travdata.eval.estimator_fit import steady_state_values

    data = collect_locomotion_rollouts(RolloutConfig(n_episodes=2, episode_s=1.0, frictions=((1.0, 1.0),)))
    assert not data.terminated.any()
    constant = dataclasses.replace(data, reward=np.where(data.episode == 0, 0.02, 0.05))
    returns = constant.discounted_returns(0.99, values=steady_state_values(constant, 0.99, tail_s=0.5))
    np.testing.assert_allclose(returns, np.where(data.episode == 0, 2.0, 5.0), rtol=1e-9)


def test_builtin_spec_bound_to_the_simulators_columns_builds_the_rollouts_own_critic_inputs() -> None:
    data = collect_locomotion_rollouts(RolloutConfig(n_episodes=2, episode_s=0.5))
    bound = bind_to_features(default_spec(), sim_feature_table(), SIM_FEATURES)
    np.testing.assert_array_equal(critic_obs(bound, data), data.critic_obs)


def test_flat_calibration_shifts_only_v_flat_so_t_value_averages_zero_on_flat_walks(tmp_path):
    calibrated = fit_estimator(EstimatorFitConfig(**TINY), tmp_path / "cal.safetensors")
    plain = fit_estimator(EstimatorFitConfig(calibrate_flat=False, **TINY), tmp_path / "plain.safetensors")
    cal = load_estimator(tmp_path / "cal.safetensors").estimator
    raw = load_estimator(tmp_path / "plain.safetensors").estimator
    assert "v_flat_calibration" not in raw.provenance and "--no-calibrate-flat" in plain.report["command"]
    offset = calibrated.report["v_flat_calibration"]["offset"]

    # V_terrain is untouched; V_flat moves by the offset everywhere.
    for (w_c, b_c), (w_r, b_r) in zip(cal.v_terrain.linear_layers(), raw.v_terrain.linear_layers(), strict=True):
        assert torch.equal(w_c, w_r) and torch.equal(b_c, b_r)
    commands = np.random.default_rng(0).uniform(-1.0, 1.0, (50, 3))
    np.testing.assert_allclose(
        plain_forward(cal.v_flat, commands), plain_forward(raw.v_flat, commands) - offset, rtol=0, atol=1e-5
    )

    # The offset is the uncalibrated T_value's mean on the calibration's flat walks (recomputed here from the
    # saved file), and the calibrated file's T_value averages zero on them.
    flat = collect_locomotion_rollouts(RolloutConfig(n_episodes=4, episode_s=2.0, seed=9, frictions=((1.0, 1.0),)))
    settled = flat.time_s >= 1.0
    obs = critic_obs(bind_to_features(default_spec(), sim_feature_table(), SIM_FEATURES), flat)[settled]
    t_raw = plain_forward(raw.v_flat, flat.command[settled]) - plain_forward(raw.v_terrain, obs)
    t_cal = plain_forward(cal.v_flat, flat.command[settled]) - plain_forward(cal.v_terrain, obs)
    assert offset == pytest.approx(float(t_raw.mean()), abs=1e-5)
    assert abs(float(t_cal.mean())) < 1e-4
