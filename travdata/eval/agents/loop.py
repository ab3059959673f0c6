"""The online training loop for any learner on a Gymnasium environment with a Box action space.

Actions leave the learner in [-1, 1] and are mapped affinely onto the environment's bounds. The loop is
what the Pendulum tests and the planners' chunked training (travdata.eval.planner.training) share: collect
a step, store it, update once the warm-up is over, and evaluate the deterministic policy every `eval_every`
steps (metrics under `eval/`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from travdata.eval.agents.buffers import MixedSampler, ReplayBuffer
from travdata.eval.agents.protocol import Learner


@dataclass(frozen=True)
class LoopConfig:
    """Budget and schedule of one online run."""

    total_steps: int
    """Environment steps to collect."""
    start_steps: int = 0
    """Steps with uniformly random actions before the policy acts and updates begin."""
    eval_every: int = 0
    """Evaluate every this many environment steps (0: only at the end)."""
    eval_episodes: int = 5
    """Episodes per evaluation, deterministic actions."""
    seed: int = 0
    """Seed of the environment resets and of the warm-up actions."""


EVAL_SEED_BASE = 10_000
"""Evaluation episodes of a run with seed s reset with seeds EVAL_SEED_BASE + s, + s + 1, ..."""


def to_env_action(action: np.ndarray, space: gym.spaces.Box) -> np.ndarray:
    """Map an action in [-1, 1] onto the Box `space` (affine, per dimension)."""
    low, high = space.low.astype(np.float32), space.high.astype(np.float32)
    return low + (np.clip(action, -1.0, 1.0) + 1.0) * 0.5 * (high - low)


def evaluate(env: gym.Env, policy: Callable[[np.ndarray], np.ndarray], episodes: int, seed: int) -> dict[str, float]:
    """Mean undiscounted return and length of `episodes` episodes of `policy` (obs -> action in [-1, 1])."""
    returns, lengths = [], []
    for ep in range(episodes):
        obs, _ = env.reset(seed=seed + ep)
        total, steps, done = 0.0, 0, False
        while not done:
            obs, reward, term, trunc, _ = env.step(to_env_action(policy(obs), env.action_space))
            total, steps, done = total + float(reward), steps + 1, term or trunc
        returns.append(total)
        lengths.append(steps)
    return {"eval/return": float(np.mean(returns)), "eval/length": float(np.mean(lengths))}


def run_online(
    env: gym.Env,
    eval_env: gym.Env,
    learner: Learner,
    online: ReplayBuffer,
    sampler: MixedSampler,
    config: LoopConfig,
) -> list[dict[str, float]]:
    """Train `learner` online for `config.total_steps`; returns one metrics dict per evaluation.

    Each dict holds `charts/env_steps`, the `eval/` metrics and the last update's `losses/`/`train/` metrics.
    """
    rng = np.random.default_rng(config.seed)
    obs, _ = env.reset(seed=config.seed)
    curve: list[dict[str, float]] = []
    metrics: dict[str, float] = {}
    every = config.eval_every or config.total_steps
    for step in range(1, config.total_steps + 1):
        if step <= config.start_steps:
            action = rng.uniform(-1.0, 1.0, env.action_space.shape).astype(np.float32)
        else:
            action = learner.act(obs.astype(np.float32))
        next_obs, reward, term, trunc, _ = env.step(to_env_action(action, env.action_space))
        online.add(obs.astype(np.float32), action, float(reward), next_obs.astype(np.float32), bool(term))
        obs = next_obs
        if term or trunc:
            obs, _ = env.reset()
        if step > config.start_steps:
            metrics = learner.update(
                sampler.sample_updates(learner.batch_rows // learner.minibatches, learner.minibatches)
            )
        if step % every == 0 or step == config.total_steps:
            policy = lambda o: learner.act(o.astype(np.float32), deterministic=True)  # noqa: E731
            result = evaluate(eval_env, policy, config.eval_episodes, seed=EVAL_SEED_BASE + config.seed)
            curve.append({"charts/env_steps": float(step), **result, **metrics})
    return curve


__all__ = ["EVAL_SEED_BASE", "LoopConfig", "evaluate", "run_online", "to_env_action"]
