"""The planner's reward terms, computed per frame from a dataset's own columns (paper Eqs. rewards, rewards2).

    r_goal    = v_xy,world . (x_goal - x) + arrive_bonus * arrived      v_world = R(yaw) v_body,xy
    r_FoV     = v_x (body frame)
    r_terrain = -T
    r         = w_goal r_goal + w_fov r_FoV + w_terrain r_terrain        (0.2, 0.02, 0.5 by default)

The terms `reward.*` of frame t come from frame t's state. `next.reward` and `next.done` follow LeRobot's
convention: at frame t they are the reward and the end flag of the step that frame t's action leads to, so
they are the combined reward of frame t+1 and whether the episode is over there (an arrival, with
arrived = ||x_goal - x|| < arrive_radius_m, or the episode's last frame). An episode's last frame has no
successor: its `next.reward` repeats its own reward and its `next.done` is true.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from travdata.errors import ConfigError, FeatureSpecError
from travdata.io import features as F


@dataclass(frozen=True)
class RewardWeights:
    """Weights and constants of the planner reward; defaults are the paper's."""

    goal: float = 0.2
    """Weight of r_goal."""
    fov: float = 0.02
    """Weight of r_FoV."""
    terrain: float = 0.5
    """Weight of r_terrain = -T."""
    arrive_bonus: float = 10.0
    """Bonus added to r_goal on arrival."""
    arrive_radius_m: float = 0.5
    """Distance to the goal that counts as arrived."""

    def __post_init__(self) -> None:
        if self.arrive_radius_m <= 0:
            raise ConfigError(f"arrive_radius_m must be positive, got {self.arrive_radius_m}")

    def to_dict(self) -> dict:
        """JSON-ready form recorded with a relabelled dataset."""
        return {
            "goal": self.goal,
            "fov": self.fov,
            "terrain": self.terrain,
            "arrive_bonus": self.arrive_bonus,
            "arrive_radius_m": self.arrive_radius_m,
        }


REWARD_FEATURES = (F.VELOCITY, F.POSE, F.GOAL)
"""Features the reward terms read: velocity (3), pose (3) and goal (2)."""
REWARD_WIDTHS = {F.VELOCITY: 3, F.POSE: 3, F.GOAL: 2}


def planner_rewards(
    columns: Mapping[str, np.ndarray], episode: np.ndarray, cost: np.ndarray, weights: RewardWeights
) -> dict[str, np.ndarray]:
    """Reward terms (N,) each, keyed by their dataset feature names.

    Args:
        columns: observation.velocity (N, 3), observation.pose (N, 3), observation.goal (N, 2).
        episode: episode index per frame (N,), frames of an episode contiguous.
        cost: traversability cost T (N,).
    """
    for name in REWARD_FEATURES:
        if name not in columns:
            raise FeatureSpecError(f"the planner reward needs feature {name!r}, which the dataset lacks")
    vel = np.asarray(columns[F.VELOCITY], np.float64).reshape(len(cost), -1)
    pose = np.asarray(columns[F.POSE], np.float64).reshape(len(cost), -1)
    goal = np.asarray(columns[F.GOAL], np.float64).reshape(len(cost), -1)
    yaw = pose[:, 2]
    c, s = np.cos(yaw), np.sin(yaw)
    v_world = np.stack([c * vel[:, 0] - s * vel[:, 1], s * vel[:, 0] + c * vel[:, 1]], axis=1)
    to_goal = goal[:, :2] - pose[:, :2]
    arrived = np.linalg.norm(to_goal, axis=1) < weights.arrive_radius_m
    r_goal = np.sum(v_world * to_goal, axis=1) + weights.arrive_bonus * arrived
    r_fov = vel[:, 0]
    r_terrain = -np.asarray(cost, np.float64)
    ep = np.asarray(episode).reshape(-1)
    last = np.ones(len(ep), dtype=bool)
    last[:-1] = ep[1:] != ep[:-1]
    reward = weights.goal * r_goal + weights.fov * r_fov + weights.terrain * r_terrain
    ended = arrived | last
    successor = np.arange(len(ep)) + 1
    successor[last] -= 1  # the last frame of an episode stands for its own successor
    return {
        "reward.goal": r_goal,
        "reward.fov": r_fov,
        "reward.terrain": r_terrain,
        "next.reward": reward[successor],
        "next.done": ended[successor],
    }


__all__ = ["REWARD_FEATURES", "REWARD_WIDTHS", "RewardWeights", "planner_rewards"]
