"""The learners solve small control tasks within a CI budget (Pendulum-v1 and a synthetic BC expert).

Thresholds were measured on this code: a random policy scores about -1200 to -1600 on Pendulum, the
hand-written expert about -130; vanilla SAC (64x64, lr 1e-3) reaches about -90 to -130 after 3000 steps,
RLPD without offline data (UTD 2) about -85 after 2000, RLPD with expert data -85 and -125 after 1500 steps
(seeds 0 and 1; at 1250 it is still on the steep part of its curve, -130 to -570 over seeds 0-4) while SAC
is still far from solving it there.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from pendulum_task import expert_buffer

from travdata.eval.agents import (
    BCConfig,
    BCLearner,
    LoopConfig,
    MixedSampler,
    ReplayBuffer,
    SACLearner,
    rlpd,
    run_online,
    sac,
)

SMALL = {"hidden_dims": (64, 64), "batch_size": 128, "actor_lr": 1e-3, "critic_lr": 1e-3, "temperature_lr": 1e-3}
"""Test-sized networks and a faster learning rate; everything else is each method's default."""


@pytest.fixture(autouse=True)
def _one_thread() -> None:
    torch.set_num_threads(1)


def train_pendulum(config, steps: int, start_steps: int, offline: ReplayBuffer | None, seed: int) -> list[float]:
    """Eval returns every 250 steps of an online run on Pendulum-v1."""
    learner = SACLearner(3, 1, config)
    online = ReplayBuffer(3, 1, steps)
    sampler = MixedSampler(offline, online, config.offline_ratio, seed=seed)
    loop = LoopConfig(steps, start_steps=start_steps, eval_every=250, eval_episodes=3, seed=seed)
    curve = run_online(gym.make("Pendulum-v1"), gym.make("Pendulum-v1"), learner, online, sampler, loop)
    return [c["eval/return"] for c in curve]


@pytest.mark.slow
def test_sac_solves_pendulum() -> None:
    returns = train_pendulum(sac(**SMALL), steps=3500, start_steps=500, offline=None, seed=0)
    assert returns[0] < -700, "the untrained policy should fail; otherwise the threshold proves nothing"
    assert max(returns) > -250, returns


@pytest.mark.slow
def test_rlpd_solves_pendulum_online() -> None:
    returns = train_pendulum(rlpd(utd_ratio=2, offline_ratio=0.0, **SMALL), 2000, 500, None, seed=0)
    assert returns[0] < -700
    assert max(returns) > -250, returns


@pytest.mark.slow
def test_rlpd_with_expert_data_learns_faster_than_sac() -> None:
    """Same seeds and online budget; RLPD also samples half of every batch from expert demonstrations."""
    rlpd_curves, sac_curves = [], []
    for seed in (0, 1):
        offline = expert_buffer(episodes=5, seed=100 + seed)
        rlpd_curves.append(train_pendulum(rlpd(utd_ratio=2, **SMALL, seed=seed), 1500, 0, offline, seed))
        sac_curves.append(train_pendulum(sac(**SMALL, seed=seed), 1500, 500, None, seed))
    rlpd_auc, sac_auc = np.mean(rlpd_curves), np.mean(sac_curves)
    assert rlpd_auc > sac_auc + 300, (rlpd_curves, sac_curves)
    assert np.mean([c[-1] for c in rlpd_curves]) > -300, rlpd_curves


def test_bc_reproduces_a_known_expert() -> None:
    """Expert a = tanh(W o + c) on random observations; BC must recover it on held-out observations."""
    rng = np.random.default_rng(0)
    w, c = rng.normal(size=(4, 2)), rng.normal(size=2) * 0.3
    expert = lambda o: np.tanh(o @ w + c).astype(np.float32)  # noqa: E731
    obs = rng.normal(size=(2000, 4)).astype(np.float32)
    buf = ReplayBuffer(4, 2, len(obs))
    zeros = np.zeros(len(obs), np.float32)
    buf.add_many(obs, expert(obs), zeros, obs, zeros)
    learner = BCLearner(4, 2, BCConfig(hidden_dims=(64, 64), lr=1e-3, batch_size=128))
    sampler = MixedSampler(buf, None, offline_ratio=1.0, seed=0)
    test_obs = rng.normal(size=(500, 4)).astype(np.float32)
    before = np.mean((learner.act(test_obs) - expert(test_obs)) ** 2)
    for _ in range(1500):
        learner.update(sampler.sample(learner.batch_rows))
    after = np.mean((learner.act(test_obs) - expert(test_obs)) ** 2)
    assert before > 0.1
    assert after < 0.01, (before, after)
