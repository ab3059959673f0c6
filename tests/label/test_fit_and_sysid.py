"""Fitting from arrays: returns, V_flat, V_terrain fine-tuning, and the SysID friction baseline."""

from __future__ import annotations

import numpy as np
import pytest
from label_builders import FPS, STAND, synthetic_frames

from travdata.io import features as F
from travdata.io.critic_obs import default_critic_spec
from travdata.label.compose import TrackSpec
from travdata.label.estimator_file import EstimatorFile, load_estimator
from travdata.label.estimators import make_estimator, sysid_signal
from travdata.label.fit import TrainConfig, discounted_returns, fine_tune_v_terrain, fit_v_flat, r2_score
from travdata.label.mc_dropout import plain_forward
from travdata.label.network import mlp_init
from travdata.label.sysid import fit_sysid, history_features


def test_discounted_returns_match_the_sum_within_each_episode():
    rng = np.random.default_rng(0)
    r = rng.normal(size=12)
    ep = np.array([0] * 5 + [1] * 7)
    got = discounted_returns(r, ep, 0.9)
    for k in range(12):
        end = 5 if k < 5 else 12
        assert got[k] == pytest.approx(sum(0.9 ** (j - k) * r[j] for j in range(k, end)))


def test_history_features_are_trailing_windows_that_restart_per_episode():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(9, 2))
    ep = np.array([0, 0, 0, 0, 1, 1, 1, 1, 1])
    got = history_features(x, ep, window=3)
    for k in range(9):
        start = max(k - 2, 0 if k < 4 else 4)
        win = x[start : k + 1]
        np.testing.assert_allclose(got[k], np.r_[win.mean(0), win.std(0)], atol=1e-6)


def test_v_flat_learns_the_return_of_a_command():
    rng = np.random.default_rng(2)
    g = rng.uniform(-1, 1, (3000, 3))
    y = 2.0 - 1.5 * g[:, 0] ** 2 - 0.5 * np.abs(g[:, 2])
    res = fit_v_flat(g, y, np.arange(3000) // 100, config=TrainConfig(epochs=40, lr=3e-3))
    assert res.r2_holdout > 0.95


def test_v_terrain_keeps_the_critic_adds_dropout_and_fits_shifted_returns():
    rng = np.random.default_rng(3)
    critic = mlp_init((6, 32, 16, 1), seed=0)
    x = rng.normal(size=(4000, 6)).astype(np.float32)
    slippery = 1.0 / (1.0 + np.exp(-3.0 * (x[:, 0] - 0.5)))  # smooth "how slippery" the critic never saw
    y = plain_forward(critic, x) - 2.0 * slippery
    ep = np.arange(4000) // 100
    before = r2_score(plain_forward(critic, x), y)
    res = fine_tune_v_terrain(critic, x, y, ep, dropout_p=0.15, config=TrainConfig(epochs=30, lr=3e-3))
    assert res.net.dropout_p == 0.15 and res.net.hidden_sizes == critic.hidden_sizes
    assert res.r2_holdout > max(0.8, before + 0.2)
    assert critic.dropout_p == 0.0, "the original critic must not be modified"


def _sysid_data(n_eps: int, seed: int):
    rng = np.random.default_rng(seed)
    cols, mus, eps = [], [], []
    for e in range(n_eps):
        pool = np.full(40, rng.random() < 0.5)
        cols.append(synthetic_frames(40, rng, pool))
        mus.append(np.where(pool, 0.15, 0.8))
        eps.append(np.full(40, e))
    merged = {k: np.concatenate([c[k] for c in cols]) for k in cols[0]}
    return merged, np.concatenate(mus), np.concatenate(eps)


def test_sysid_identifies_friction_and_costs_slippery_ground_more(tmp_path):
    spec, track = default_critic_spec(STAND), TrackSpec()
    cols, mu, ep = _sysid_data(30, seed=4)
    model = fit_sysid(sysid_signal(spec, track, cols), mu, ep, FPS, window_s=1.0)
    path = tmp_path / "sysid.safetensors"
    EstimatorFile(method="sysid", critic_input=spec, track=track, sysid=model).save(path)
    test_cols, test_mu, test_ep = _sysid_data(10, seed=5)
    out = make_estimator(load_estimator(path).estimator).estimate(test_cols, test_ep, FPS)
    assert r2_score(out.extra["friction"], test_mu) > 0.7
    assert out.cost[test_mu < 0.3].mean() > out.cost[test_mu > 0.5].mean() + 0.5
    assert np.all((out.cost >= 0) & (out.cost <= 1))
    assert F.JOINT_VELOCITY in make_estimator(load_estimator(path).estimator).requirements()
