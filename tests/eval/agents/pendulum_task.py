"""Pendulum-v1 helpers for the learner tests: a hand-written swing-up expert and its demonstration buffer."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from travdata.eval.agents.buffers import ReplayBuffer

MAX_TORQUE = 2.0
"""Pendulum-v1's torque bound; learner actions in [-1, 1] are scaled by it."""


def expert_action(obs: np.ndarray) -> np.ndarray:
    """Energy-pumping swing-up plus a PD catch near the top, as a normalised action in [-1, 1].

    Pendulum-v1 has theta'' = 15 sin(theta) + 3 u with theta = 0 upright, so E = theta'^2 / 2 + 15 cos(theta)
    is 15 at rest upright and dE/dt = 3 u theta': pushing along theta' adds energy.
    """
    cos_th, sin_th, thdot = (float(v) for v in obs)
    th = np.arctan2(sin_th, cos_th)
    if cos_th > 0.8:
        u = -(12.0 * th + 2.5 * thdot)
    else:
        energy = 0.5 * thdot**2 + 15.0 * cos_th
        direction = np.sign(thdot) if thdot != 0.0 else 1.0
        u = MAX_TORQUE * direction * np.sign(15.0 - energy)
    return np.array([np.clip(u / MAX_TORQUE, -1.0, 1.0)], np.float32)


def expert_buffer(episodes: int, seed: int, noise: float = 0.1) -> ReplayBuffer:
    """Transitions of the expert with Gaussian action noise, `episodes` x 200 steps."""
    env = gym.make("Pendulum-v1")
    rng = np.random.default_rng(seed)
    buf = ReplayBuffer(3, 1, episodes * 200)
    for ep in range(episodes):
        obs, _ = env.reset(seed=seed + ep)
        done = False
        while not done:
            action = np.clip(expert_action(obs) + noise * rng.standard_normal(1), -1, 1).astype(np.float32)
            nxt, reward, term, trunc, _ = env.step(MAX_TORQUE * action)
            buf.add(obs.astype(np.float32), action, float(reward), nxt.astype(np.float32), bool(term))
            obs, done = nxt, term or trunc
    return buf
