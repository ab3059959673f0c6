"""The planner reward of a dataset's steps: `travdata.io.planner_reward` applied to its own columns.

Frame t and t+1 of an episode are the two ends of one 5 Hz planner step, as in the simulator's `PlannerEnv`;
the reward of that step is the shared function's, from observation.pose at both frames, observation.goal
at frame t, the dataset's frame period and the traversability cost T of frame t. Offline data carry no
collision detector (the paper drops r_collision for them), so its weight must be 0.

Arrivals are read from the recorded goal, the way a goal manager publishes it on a real robot as in the
paper's protocol ("the goal points are switched consecutively after the robot successfully reaches each
one") and as `travdata sim record` does (the next goal on /goal_pose at the control period of arrival):

* a step arrives when the goal of frame t+1 differs from frame t's (the goal switched during the step);
* an episode whose run ended at its last goal (the log ends with it; the simulator's recorder then stops at
  the end of that 5 Hz step) has no next goal to switch to: its last step arrives, and ends the episode as
  done, when it keeps its goal and its end frame lies within `arrive_radius_m` of that goal.

So the bonus lands on the same step as online, where it fires on the step during which a 50 Hz control
period came within the goal radius. `next.reward`, `next.done` and `next.truncated` follow LeRobot's
convention: at frame t they are the reward of the step from frame t to t+1, whether that step terminates the
episode (its last goal reached; a mid-run arrival only switches the goal, as online) and whether the episode
is cut there without terminating (Gymnasium's `truncated`: the log, or a part of a split run, ends after
frame t+1, so a learner still bootstraps from frame t+1). An episode's last frame starts no step: its
`next.reward` and `reward.*` are 0 and it repeats the end flags of the step into it, so exactly one of
`next.done` and `next.truncated` is true on the last two frames of every episode (a one-frame episode is
truncated). `reward.{goal,fov,terrain}` at frame t are
the unweighted terms of the same step, so next.reward = w_goal reward.goal + w_fov reward.fov + w_terrain
reward.terrain. What the offline reward cannot see, and online can: a fall (it ends the online episode as
terminated; the recording stops there and the episode just ends) and collisions.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from travdata.errors import ConfigError, FeatureSpecError
from travdata.io import features as F
from travdata.io.planner_reward import PlannerRewardWeights, combine, step_terms

RewardWeights = PlannerRewardWeights
"""The planner reward's weights (one class, `travdata.io.planner_reward.PlannerRewardWeights`)."""

REWARD_FEATURES = (F.POSE, F.GOAL)
"""Features the reward terms read: pose (3) and goal (2)."""
REWARD_WIDTHS = {F.POSE: 3, F.GOAL: 2}
GOAL_SWITCH_M = 1e-6
"""A goal that moves further than this between two frames has switched."""


def check_offline_weights(weights: PlannerRewardWeights) -> None:
    """ConfigError when `weights` score something a log cannot show (a collision term)."""
    if weights.collision != 0.0:
        raise ConfigError(
            f"reward weight collision is {weights.collision:g}, but relabelled data have no collision detector "
            "(the paper drops r_collision for offline data): set it to 0"
        )


def dataset_arrivals(
    pose: np.ndarray, goal: np.ndarray, episode: np.ndarray, arrive_radius_m: float
) -> tuple[np.ndarray, np.ndarray]:
    """(arrived, done), bool (N,) each, of the step from every frame (False at an episode's last frame).

    Args:
        pose: observation.pose (N, 3) x, y, yaw; goal: observation.goal (N, 2); episode: episode index (N,),
            frames of an episode contiguous and in time order.
    """
    ep = np.asarray(episode).reshape(-1)
    n = len(ep)
    has_next = np.zeros(n, dtype=bool)
    has_next[:-1] = ep[1:] == ep[:-1]
    into_last = has_next.copy()  # the step into an episode's last frame
    into_last[:-1] &= ~has_next[1:]
    into_last[-1:] = False
    goal = np.asarray(goal, np.float64).reshape(n, -1)[:, :2]
    pose = np.asarray(pose, np.float64).reshape(n, -1)
    nxt = np.minimum(np.arange(n) + 1, n - 1)
    switched = has_next & (np.abs(goal[nxt] - goal).max(axis=1) > GOAL_SWITCH_M)
    near = np.linalg.norm(pose[nxt, :2] - goal, axis=1) <= arrive_radius_m
    done = into_last & ~switched & near
    return switched | done, done


def planner_rewards(
    columns: Mapping[str, np.ndarray],
    episode: np.ndarray,
    cost: np.ndarray,
    weights: PlannerRewardWeights,
    fps: float,
) -> dict[str, np.ndarray]:
    """Reward terms and LeRobot's next.* (N,) each, keyed by their dataset feature names.

    Args:
        columns: observation.pose (N, 3), observation.goal (N, 2).
        episode: episode index per frame (N,), frames of an episode contiguous and in time order.
        cost: traversability cost T (N,) of each frame.
        fps: the dataset's frame rate (a step lasts 1 / fps seconds).
    """
    check_offline_weights(weights)
    for name in REWARD_FEATURES:
        if name not in columns:
            raise FeatureSpecError(f"the planner reward needs feature {name!r}, which the dataset lacks")
    n = len(cost)
    pose = np.asarray(columns[F.POSE], np.float64).reshape(n, -1)
    goal = np.asarray(columns[F.GOAL], np.float64).reshape(n, -1)
    ep = np.asarray(episode).reshape(-1)
    arrived, done = dataset_arrivals(pose, goal, ep, weights.arrive_radius_m)
    nxt = np.minimum(np.arange(n) + 1, max(n - 1, 0))
    terms = step_terms(
        pose[:, :2], pose[nxt, :2], pose[:, 2], pose[nxt, 2], goal[:, :2], 1.0 / fps, arrived, cost,
        arrive_bonus=weights.arrive_bonus,
    )
    last = np.ones(n, dtype=bool)
    last[:-1] = ep[1:] != ep[:-1]
    for name in terms:
        terms[name] = np.where(last, 0.0, terms[name])
    into_last = np.zeros(n, dtype=bool)  # the step into an episode's last frame
    into_last[:-1] = last[1:] & ~last[:-1]
    truncated = into_last & ~done
    prev = np.maximum(np.arange(n) - 1, 0)
    first = np.ones(n, dtype=bool)
    first[1:] = ep[1:] != ep[:-1]
    # the last frame repeats the flags of the step into it; a one-frame episode (first and last) is truncated
    done_last = last & ~first & done[prev]
    return {
        F.REWARD_GOAL: terms["goal"],
        F.REWARD_FOV: terms["fov"],
        F.REWARD_TERRAIN: terms["terrain"],
        F.NEXT_REWARD: combine(terms, weights),
        F.NEXT_DONE: done | done_last,
        F.NEXT_TRUNCATED: truncated | (last & ~done_last),
    }


__all__ = [
    "REWARD_FEATURES",
    "REWARD_WIDTHS",
    "RewardWeights",
    "check_offline_weights",
    "dataset_arrivals",
    "planner_rewards",
]
