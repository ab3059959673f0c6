"""The paper's planner reward, one function for the simulator (`PlannerEnv`) and for relabelled logs alike.

A planner step runs from frame t to frame t+1 (1/5 s). Its terms come from the robot's planar pose at both
ends, the goal it was heading to at the start, whether it arrived, and the traversability cost of frame t:

    v_xy        = (x_{t+1} - x_t) / dt                       mean world-frame planar velocity over the step
    r_goal      = v_xy . (x_goal,t - x_t) + arrive_bonus * G_arrive        paper Eq. (rewards-2a)
    r_FoV       = v_xy . (cos psi_mid, sin psi_mid)          forward speed, Eq. (rewards-2b)
    r_collision = -G_collision                               Eq. (rewards-2c)
    r_terrain   = -T_t                                       Eq. (rewards2)
    r = w_goal r_goal + w_fov r_FoV + w_terrain r_terrain + w_collision r_collision

with psi_mid the heading half-way between psi_t and psi_{t+1} (so r_FoV is the body-frame forward speed of a
step that turns). T_t is the estimator's cost of frame t: frame t's proprioception and the command issued at
frame t (the command the step tracks), which a dataset row holds and the simulator has at the step's start.

Numpy only: `travdata.sim` (online) and `travdata.label` (offline) both import it, and neither may import
the other. Weights (`PlannerRewardWeights`) default to the paper's offline and online weights (Stages 3-4,
Eq. rewards2: 0.2 r_goal + 0.02 r_FoV + 0.5 r_terrain, no collision term: "we lack a collision detector
onboard"); `STAGE2_WEIGHTS` are the depth planner's (the paper names r_goal, r_FoV and r_collision for it
but gives no weights: travdata keeps 0.2 and 0.02 and weighs a collision 1.0).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields, replace

import numpy as np

from travdata.errors import ConfigError

TERMS = ("goal", "fov", "terrain", "collision")
"""The reward terms, in the order `combine` weighs them."""


@dataclass(frozen=True)
class PlannerRewardWeights:
    """Weights and constants of the planner reward; the defaults are the paper's Eq. (rewards2)."""

    goal: float = 0.2
    """Weight of r_goal."""
    fov: float = 0.02
    """Weight of r_FoV."""
    terrain: float = 0.5
    """Weight of r_terrain = -T."""
    collision: float = 0.0
    """Weight of r_collision = -G_collision; 0 in Stages 3-4 (the paper drops it), 1.0 in `STAGE2_WEIGHTS`."""
    arrive_bonus: float = 10.0
    """Added to r_goal on the step that reaches a goal (the paper's 10 G_arrive)."""
    arrive_radius_m: float = 0.5
    """Distance to the goal that counts as arrived (the paper's 0.5 m). Online the scene's goal radius (0.5 m
    in every preset) decides; offline it is read only at an episode's last step (see `label.rewards`)."""

    def __post_init__(self) -> None:
        for f in fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, int | float) or not math.isfinite(value):
                raise ConfigError(f"reward weight {f.name} must be a finite number, got {value!r}")
        if self.arrive_radius_m <= 0:
            raise ConfigError(f"arrive_radius_m must be positive, got {self.arrive_radius_m}")

    def to_dict(self) -> dict[str, float]:
        """JSON-ready form (recorded with a relabelled dataset and in benchmark keys)."""
        return {f.name: float(getattr(self, f.name)) for f in fields(self)}


OFFLINE_WEIGHTS = PlannerRewardWeights()
"""Stages 3-4 (offline data and the RGB-D planner online): the paper's Eq. (rewards2)."""
STAGE2_WEIGHTS = replace(OFFLINE_WEIGHTS, terrain=0.0, collision=1.0)
"""Stage 2 (depth planner in simulation): r_goal, r_FoV and r_collision; no terrain term."""


def step_terms(
    x0: np.ndarray,
    x1: np.ndarray,
    yaw0: np.ndarray,
    yaw1: np.ndarray,
    goal0: np.ndarray,
    dt_s: float | np.ndarray,
    arrived: np.ndarray,
    cost: np.ndarray,
    collided: np.ndarray | None = None,
    arrive_bonus: float = OFFLINE_WEIGHTS.arrive_bonus,
) -> dict[str, np.ndarray]:
    """The four unweighted terms of N planner steps, float64 (N,) each, keyed by `TERMS`.

    Args:
        x0, x1: planar position (N, 2) at the start and the end of each step, metres (world / odom frame).
        yaw0, yaw1: heading (N,) at the start and the end, radians.
        goal0: the goal (N, 2) the robot was heading to at the start of the step, metres.
        dt_s: step duration, seconds (scalar or (N,)).
        arrived: (N,) whether the step reached its goal.
        cost: traversability cost T (N,) of the step's start frame.
        collided: (N,) whether the robot touched an obstacle during the step; None: not observed (0).
    """
    x0, x1 = np.asarray(x0, np.float64).reshape(-1, 2), np.asarray(x1, np.float64).reshape(-1, 2)
    n = len(x0)
    dt = np.broadcast_to(np.asarray(dt_s, np.float64), (n,))
    if np.any(~np.isfinite(dt) | (dt <= 0)):
        raise ConfigError(f"planner step durations must be positive, got {np.unique(dt)[:5].tolist()}")
    v_xy = (x1 - x0) / dt[:, None]
    yaw0 = np.asarray(yaw0, np.float64).reshape(n)
    turn = (np.asarray(yaw1, np.float64).reshape(n) - yaw0 + np.pi) % (2 * np.pi) - np.pi
    mid = yaw0 + 0.5 * turn
    to_goal = np.asarray(goal0, np.float64).reshape(n, 2) - x0
    bonus = arrive_bonus * np.asarray(arrived, bool).reshape(n)
    hit = np.zeros(n) if collided is None else np.asarray(collided, bool).reshape(n).astype(np.float64)
    return {
        "goal": np.sum(v_xy * to_goal, axis=1) + bonus,
        "fov": v_xy[:, 0] * np.cos(mid) + v_xy[:, 1] * np.sin(mid),
        "terrain": -np.asarray(cost, np.float64).reshape(n),
        "collision": -hit,
    }


def combine(terms: Mapping[str, np.ndarray], weights: PlannerRewardWeights) -> np.ndarray:
    """The planner reward r (N,) from `step_terms`' terms: their sum weighted by `weights`."""
    return sum(getattr(weights, name) * np.asarray(terms[name], np.float64) for name in TERMS)


__all__ = ["OFFLINE_WEIGHTS", "STAGE2_WEIGHTS", "TERMS", "PlannerRewardWeights", "combine", "step_terms"]
