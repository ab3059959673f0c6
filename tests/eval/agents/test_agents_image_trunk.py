"""A planner that sees depth images: the CNN trunk inside SACLearner learns from critic gradients alone."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from travdata.eval.agents import MixedSampler, ReplayBuffer, SACLearner, load_learner, sac
from travdata.eval.encoders import EncoderSpec, ImageStateEncoder, load_encoder, save_encoder

SPEC = EncoderSpec("depth", image_size=16, embed_dim=8, channels=(8, 16), max_depth_m=4.0)


@pytest.fixture(autouse=True)
def _one_thread() -> None:
    torch.set_num_threads(1)


def obstacle_images(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Depth frames (n, 16, 16) with a near box on the left or right; the right reaction is to turn away."""
    # a background whose distance varies a lot from frame to frame (what random features mostly encode),
    # and a small near box that decides the answer
    depth = rng.uniform(1.5, 4.0, (n, 1, 1)) + rng.normal(0, 0.2, (n, 16, 16))
    left = rng.random(n) < 0.5
    for i in range(n):
        x, y = rng.integers(0, 5) + (0 if left[i] else 8), rng.integers(0, 12)
        depth[i, y : y + 3, x : x + 3] = 0.3
    depth = depth.astype(np.float32)
    return depth, np.where(left, 1.0, -1.0).astype(np.float32)


def bandit_buffer(trunk: ImageStateEncoder, n: int, seed: int) -> ReplayBuffer:
    """One-step episodes: random action, reward -(a - best)^2, terminal."""
    rng = np.random.default_rng(seed)
    depth, best = obstacle_images(n, rng)
    obs = np.stack([trunk.flatten(d[None], np.zeros(1)) for d in depth])
    action = rng.uniform(-1, 1, (n, 1)).astype(np.float32)
    reward = -((action[:, 0] - best) ** 2)
    buf = ReplayBuffer(trunk.obs_dim, 1, n)
    buf.add_many(obs, action, reward.astype(np.float32), obs, np.ones(n, np.float32))
    return buf


def make_learner() -> SACLearner:
    trunk = ImageStateEncoder(SPEC, history=1, state_dim=1)
    cfg = sac(hidden_dims=(32, 32), batch_size=64, offline_ratio=1.0, actor_lr=1e-3, critic_lr=1e-3)
    return SACLearner(trunk.obs_dim, 1, cfg, encoder=trunk)


def test_depth_trunk_learns_to_turn_away_from_obstacles() -> None:
    learner = make_learner()
    sampler = MixedSampler(bandit_buffer(learner.encoder, 512, 0), None, 1.0, seed=0)
    for _ in range(400):
        learner.update(sampler.sample(learner.batch_rows))
    depth, best = obstacle_images(200, np.random.default_rng(1))
    obs = np.stack([learner.encoder.flatten(d[None], np.zeros(1)) for d in depth])
    agree = np.mean(np.sign(learner.act(obs, deterministic=True)[:, 0]) == best)
    assert agree > 0.9, agree  # a frozen random trunk scores about 0.5 here


def test_trunk_round_trips_through_learner_checkpoint_and_encoder_artifact(tmp_path: Path) -> None:
    learner = make_learner()
    sampler = MixedSampler(bandit_buffer(learner.encoder, 64, 0), None, 1.0, seed=0)
    before = [p.clone() for p in learner.encoder.parameters()]
    learner.update(sampler.sample(learner.batch_rows))
    assert any(not torch.equal(a, b) for a, b in zip(before, learner.encoder.parameters(), strict=True))
    learner.save(tmp_path / "ckpt")
    resumed = load_learner(tmp_path / "ckpt")
    state = sampler.rng_state()
    expected = learner.update(sampler.sample(learner.batch_rows))
    sampler.set_rng_state(state)
    assert resumed.update(sampler.sample(resumed.batch_rows)) == expected
    save_encoder(tmp_path / "phi_depth.safetensors", learner.encoder.conv)
    frozen = load_encoder(tmp_path / "phi_depth.safetensors")
    depth, _ = obstacle_images(3, np.random.default_rng(2))
    with torch.no_grad():
        direct = learner.encoder.conv(torch.as_tensor(learner.encoder.flatten(depth, [])).reshape(3, 1, 16, 16))
    np.testing.assert_allclose(frozen.embed(depth), direct.numpy(), atol=1e-6)
