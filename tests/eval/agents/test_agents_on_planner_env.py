"""The learners on travdata.sim's planner environment: flat observations laid out like the offline buffer."""

from __future__ import annotations

import numpy as np
import torch

from travdata.eval.agents import LoopConfig, MixedSampler, ReplayBuffer, SACLearner, run_online, sac
from travdata.eval.encoders import ConvEncoder, EncoderSpec, FrozenEncoder
from travdata.eval.planner import FlatPlannerEnv
from travdata.sim.planner_env import PlannerEnv, PlannerEnvConfig


def make_env() -> FlatPlannerEnv:
    torch.manual_seed(0)
    depth = FrozenEncoder(ConvEncoder(EncoderSpec("depth", image_size=16, embed_dim=4, channels=(4, 8))))
    rgb = FrozenEncoder(ConvEncoder(EncoderSpec("rgb", image_size=16, embed_dim=4, channels=(4, 8))))
    config = PlannerEnvConfig(n_depth=2, n_rgb=1, episode_s=1.0)
    return FlatPlannerEnv(PlannerEnv(config, depth_encoder=depth, rgb_encoder=rgb), use_depth=True, use_rgb=True)


def test_sac_runs_on_the_planner_env_and_stores_offline_layout() -> None:
    torch.set_num_threads(1)
    env, eval_env = make_env(), make_env()
    obs_dim = env.observation_space.shape[0]
    assert obs_dim == 2 * 4 + 4 + 8
    learner = SACLearner(obs_dim, 3, sac(hidden_dims=(16, 16), batch_size=4))
    online = ReplayBuffer(obs_dim, 3, 100)
    sampler = MixedSampler(None, online, 0.0, seed=0)
    curve = run_online(env, eval_env, learner, online, sampler, LoopConfig(8, start_steps=4, eval_episodes=1))
    assert len(curve) == 1 and np.isfinite(curve[0]["eval/return"]) and "losses/critic" in curve[0]
    first = online.get(np.arange(1))
    # the first step starts from a zero command, so nothing is clipped: o' carries a as previous action
    np.testing.assert_allclose(first["next_obs"][0, 15:18], first["action"][0], atol=1e-5)
