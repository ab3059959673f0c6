"""Shared parts of the learners: ensemble layers, actor, sampler, configs, determinism, checkpoints."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import torch

from travdata.errors import ConfigError
from travdata.eval.agents import (
    BCConfig,
    CheckpointError,
    MixedSampler,
    ReplayBuffer,
    SACConfig,
    SACLearner,
    load_learner,
    make_learner,
    rlpd,
    rlpd_droq,
    sac,
    sac_bc,
)
from travdata.eval.agents.networks import EnsembleCritic, EnsembleLinear, TanhGaussianActor

OBS, ACT = 5, 2
TINY = {"hidden_dims": (32, 32), "batch_size": 16}


@pytest.fixture(autouse=True)
def _one_thread() -> None:
    torch.set_num_threads(1)


def filled(n: int, seed: int) -> ReplayBuffer:
    rng = np.random.default_rng(seed)
    buf = ReplayBuffer(OBS, ACT, n)
    f32 = lambda *s: rng.normal(size=s).astype(np.float32)  # noqa: E731
    buf.add_many(f32(n, OBS), np.tanh(f32(n, ACT)), f32(n), f32(n, OBS), (rng.random(n) < 0.1).astype(np.float32))
    return buf


def test_ensemble_linear_equals_each_member_alone() -> None:
    torch.manual_seed(0)
    layer = EnsembleLinear(6, 4, n=3)
    x = torch.randn(7, 6)
    out = layer(x)
    for i in range(3):
        torch.testing.assert_close(out[i], x @ layer.weight[i] + layer.bias[i])


@pytest.mark.parametrize("layer_norm", [False, True])
def test_subset_of_critics_equals_those_rows_of_the_full_ensemble(layer_norm: bool) -> None:
    torch.manual_seed(0)
    critic = EnsembleCritic(OBS, ACT, (16, 16), n=10, layer_norm=layer_norm)
    obs, act = torch.randn(8, OBS), torch.randn(8, ACT)
    members = torch.tensor([7, 2])
    torch.testing.assert_close(critic(obs, act, members, train=False), critic(obs, act, train=False)[members])


def test_actor_log_prob_matches_torch_tanh_normal() -> None:
    torch.manual_seed(0)
    actor = TanhGaussianActor(OBS, ACT, (16,))
    obs = torch.randn(64, OBS)
    action, logp = actor.sample(obs, torch.Generator().manual_seed(1))
    mean, log_std = actor._mean_log_std(obs)
    dist = torch.distributions.TransformedDistribution(
        torch.distributions.Normal(mean, log_std.exp()), [torch.distributions.TanhTransform()]
    )
    keep = action.abs().max(-1).values < 0.999  # torch's inverse tanh is unstable at the edges
    torch.testing.assert_close(logp[keep], dist.log_prob(action).sum(-1)[keep], atol=1e-3, rtol=1e-4)


@pytest.mark.parametrize("ratio", [0.0, 0.25, 0.5, 1.0])
def test_sampler_draws_the_offline_share_from_the_offline_buffer(ratio: float) -> None:
    offline, online = filled(50, 0), filled(60, 1)
    batch = MixedSampler(offline, online, ratio, seed=0).sample(64)
    n_off = round(ratio * 64)
    assert batch.offline.sum().item() == n_off
    off_rows = {tuple(r) for r in offline.get(np.arange(50))["obs"].round(5)}
    on_rows = {tuple(r) for r in online.get(np.arange(60))["obs"].round(5)}
    got = [tuple(r) for r in batch.obs.numpy().round(5)]
    assert all(r in off_rows for r in got[:n_off]) and all(r in on_rows for r in got[n_off:])


def test_ring_buffer_overwrites_the_oldest() -> None:
    buf = ReplayBuffer(1, 1, capacity=3)
    for i in range(5):
        buf.add(np.array([i], np.float32), np.zeros(1, np.float32), 0.0, np.zeros(1, np.float32), False)
    assert len(buf) == 3
    assert sorted(buf.get(np.arange(3))["obs"][:, 0].tolist()) == [2.0, 3.0, 4.0]


@pytest.mark.parametrize(
    "bad",
    [
        {"num_qs": 2, "num_min_qs": 3},
        {"offline_ratio": 1.5},
        {"critic_dropout": 1.0},
        {"utd_ratio": 0},
        {"bc_weight": 2.5, "offline_ratio": 0.0},
    ],
)
def test_invalid_configs_are_rejected(bad: dict) -> None:
    with pytest.raises(ConfigError):
        SACConfig(**bad)


def test_variant_defaults_follow_the_methods() -> None:
    r, s, b = rlpd(), sac(), sac_bc()
    assert (r.num_qs, r.num_min_qs, r.critic_layer_norm, r.offline_ratio, r.batch_size) == (10, 2, True, 0.5, 256)
    assert (r.actor_lr, r.tau, r.gamma, r.init_temperature, r.target_entropy_scale) == (3e-4, 0.005, 0.99, 1.0, 0.5)
    assert (s.num_qs, s.offline_ratio, s.target_entropy_scale, s.bc_weight) == (2, 0.0, 1.0, 0.0)
    assert (b.offline_ratio, b.bc_weight) == (0.5, 2.5)
    d = rlpd_droq()
    assert (d.utd_ratio, d.critic_dropout, d.critic_layer_norm, d.num_qs) == (20, 0.01, True, 10)


def test_bc_term_is_computed_on_offline_rows_only() -> None:
    learner = SACLearner(OBS, ACT, sac_bc(**TINY))
    batch = MixedSampler(filled(40, 0), filled(40, 1), 0.5, seed=0).sample(16)
    with torch.no_grad():
        err = (learner.actor.mode(batch.obs) - batch.action).pow(2).mean(-1)
    metrics = learner.update(batch)
    assert metrics["losses/bc"] == pytest.approx(err[:8].mean().item(), rel=1e-5)
    assert metrics["losses/bc"] != pytest.approx(err.mean().item(), rel=1e-3)


CONFIGS = {
    "rlpd_droq": rlpd(**TINY, utd_ratio=3, critic_dropout=0.01),
    "sac": sac(**TINY),
    "sac_bc": sac_bc(**TINY),
    "bc": BCConfig(**TINY),
}


def run_updates(learner, sampler: MixedSampler, n: int) -> list[dict[str, float]]:
    return [learner.update(sampler.sample(learner.batch_rows)) for _ in range(n)]


def make(config, seed: int = 0):
    ratio = getattr(config, "offline_ratio", 1.0)
    sampler = MixedSampler(filled(100, 0), filled(100, 1) if ratio < 1 else None, ratio, seed=seed)
    return make_learner(config, OBS, ACT), sampler


def params(learner) -> list[torch.Tensor]:
    mods = [learner.actor] + [getattr(learner, m) for m in ("critic", "target_critic") if hasattr(learner, m)]
    return [p.detach().clone() for m in mods for p in m.state_dict().values()]


@pytest.mark.parametrize("name", list(CONFIGS))
def test_same_seed_same_run(name: str) -> None:
    (a, sa), (b, sb) = make(CONFIGS[name]), make(CONFIGS[name])
    assert run_updates(a, sa, 5) == run_updates(b, sb, 5)
    for x, y in zip(params(a), params(b), strict=True):
        torch.testing.assert_close(x, y, rtol=0, atol=0)


def test_other_seed_other_run() -> None:
    (a, sa), (b, sb) = make(CONFIGS["rlpd_droq"]), make(rlpd(**TINY, utd_ratio=3, critic_dropout=0.01, seed=1))
    assert run_updates(a, sa, 3) != run_updates(b, sb, 3)


@pytest.mark.parametrize("name", list(CONFIGS))
def test_resume_from_checkpoint_continues_identically(name: str, tmp_path: Path) -> None:
    learner, sampler = make(CONFIGS[name])
    run_updates(learner, sampler, 3)
    learner.save(tmp_path / "ckpt")
    rng_state = json.loads(json.dumps(sampler.rng_state()))
    expected = run_updates(learner, sampler, 4)

    resumed = load_learner(tmp_path / "ckpt")
    sampler.set_rng_state(rng_state)
    assert run_updates(resumed, sampler, 4) == expected
    for x, y in zip(params(learner), params(resumed), strict=True):
        torch.testing.assert_close(x, y, rtol=0, atol=0)
    obs = np.zeros((3, OBS), np.float32)
    np.testing.assert_array_equal(learner.act(obs), resumed.act(obs))


def test_replay_buffer_round_trips(tmp_path: Path) -> None:
    buf = filled(20, 0)
    buf.save(tmp_path / "buf.safetensors")
    back = ReplayBuffer.load(tmp_path / "buf.safetensors")
    for key, value in buf.get(np.arange(20)).items():
        np.testing.assert_array_equal(back.get(np.arange(20))[key], value)


def test_corrupt_checkpoint_is_a_checkpoint_error(tmp_path: Path) -> None:
    learner, _ = make(CONFIGS["sac"])
    learner.save(tmp_path / "ckpt")
    (tmp_path / "ckpt" / "model.safetensors").write_bytes(b"not a tensor file")
    with pytest.raises(CheckpointError, match="cannot read"):
        load_learner(tmp_path / "ckpt")


def test_checkpoint_with_unknown_config_field_is_rejected(tmp_path: Path) -> None:
    learner, _ = make(CONFIGS["sac"])
    learner.save(tmp_path / "ckpt")
    state = json.loads((tmp_path / "ckpt" / "state.json").read_text())
    state["config"]["fields"]["num_qz"] = 3
    (tmp_path / "ckpt" / "state.json").write_text(json.dumps(state))
    with pytest.raises(ConfigError, match="num_qz"):
        load_learner(tmp_path / "ckpt")


@pytest.mark.parametrize("field", ["backup_entropy", "critic_layer_norm"])
def test_switches_change_the_update(field: str) -> None:
    base = rlpd(**TINY)
    (a, sa), (b, sb) = make(base), make(SACConfig(**{**base.__dict__, field: not getattr(base, field)}))
    assert a.update(sa.sample(a.batch_rows))["losses/critic"] != b.update(sb.sample(b.batch_rows))["losses/critic"]


@pytest.mark.parametrize("name", ["sac", "bc"])
def test_checkpoint_missing_an_entry_is_a_checkpoint_error(name: str, tmp_path: Path) -> None:
    learner, _ = make(CONFIGS[name])
    learner.save(tmp_path / "ckpt")
    state = json.loads((tmp_path / "ckpt" / "state.json").read_text())
    assert state["travdata_version"] != ""
    del state["obs_dim"]
    (tmp_path / "ckpt" / "state.json").write_text(json.dumps(state))
    with pytest.raises(CheckpointError, match="obs_dim"):
        load_learner(tmp_path / "ckpt")


@pytest.mark.parametrize("ratio", [0.0, 0.5, 1.0])
def test_sample_updates_keeps_the_offline_share_in_every_minibatch(ratio: float) -> None:
    offline, online = filled(50, 0), filled(60, 1)
    batch = MixedSampler(offline, online, ratio, seed=0).sample_updates(16, 4)
    n_off = round(ratio * 16)
    off_rows = {tuple(r) for r in offline.get(np.arange(50))["obs"].round(5)}
    on_rows = {tuple(r) for r in online.get(np.arange(60))["obs"].round(5)}
    for i in range(4):
        mb = batch.slice(16 * i, 16 * (i + 1))
        got = [tuple(r) for r in mb.obs.numpy().round(5)]
        assert mb.offline.tolist() == [1.0] * n_off + [0.0] * (16 - n_off)
        assert all(r in off_rows for r in got[:n_off]) and all(r in on_rows for r in got[n_off:])
    assert len({tuple(r) for r in batch.obs.numpy().round(5)}) > 16, "minibatches must not repeat one draw"


@pytest.mark.parametrize("p", [0.01, 0.3])
def test_dropout_mask_drops_every_position_independently_at_rate_p(p: float) -> None:
    from travdata.eval.agents.networks import dropout_mask

    gen = torch.Generator().manual_seed(0)
    masks = torch.stack([dropout_mask((3, 40), p, gen, "cpu") for _ in range(3000)]).double()
    per_position = masks.mean(0)  # each of the 120 positions, first and last included
    sigma = math.sqrt(p * (1 - p) / 3000)
    assert (per_position - p).abs().max() < 5 * sigma
    counts = masks.sum((1, 2))  # Binomial(120, p) if positions are independent
    assert counts.var().item() == pytest.approx(120 * p * (1 - p), rel=0.15)
