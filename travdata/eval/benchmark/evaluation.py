"""Scoring a trained planner on the test scenes with the paper's metrics, one episode per goal.

Each goal is an episode from the scene's start pose that ends on arrival (within 0.5 m), a fall, or after
`goal_timeout_s`. Per episode: average speed (path length / time, m/s), traversability cost (seconds with
the trunk over pool ground, the simulator's ground truth), collisions (separate contact episodes with
obstacles) and success. Goals are taken in order from the scene's fixed goal sequences (GOAL_SEEDS), so
every method and seed faces the same goals.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from travdata.eval.benchmark.adapters import FlatPlannerEnv
from travdata.eval.benchmark.envs import TEST_SCENES, env_config
from travdata.eval.benchmark.profile import BenchmarkProfile

METRICS = ("speed_m_s", "trav_cost_s", "collisions", "success")
"""Per-scene metrics, each the mean over the scene's goal episodes."""


def test_goals(scene: str, n: int) -> list[tuple[float, float]]:
    """The first `n` goals of `scene`'s goal sequences, sequence after sequence."""
    from travdata.sim.scene import GOAL_SEEDS, generate_scene

    goals: list[tuple[float, float]] = []
    for k in range(len(GOAL_SEEDS)):
        goals.extend(generate_scene(scene, None, k).goals)
        if len(goals) >= n:
            break
    if len(goals) < n:
        reps = -(-n // len(goals))
        goals = (goals * reps)[:n]
    return goals[:n]


def run_goal(env: FlatPlannerEnv, goal: tuple[float, float], act: Callable[[np.ndarray], np.ndarray]) -> dict[str, Any]:
    """One evaluation episode towards `goal`; returns its metrics and the (x, y) trajectory."""
    from travdata.eval.agents.loop import to_env_action

    inner = env.unwrapped
    spec = dataclasses.replace(inner.scene, goals=(tuple(goal),))
    inner.scene = spec
    inner.world.scene = spec
    inner.world.goals = np.asarray(spec.goals, dtype=float)
    obs, info = env.reset(options={"keep_goals": True})
    xy = [np.asarray(info["xy"], float)]
    done = False
    while not done:
        obs, _, term, trunc, info = env.step(to_env_action(act(obs), env.action_space))
        xy.append(np.asarray(info["xy"], float))
        done = term or trunc
    time_s = float(info["time_s"])
    return {
        "goal": [float(goal[0]), float(goal[1])],
        "success": float(info["goals_reached"] >= 1),
        "time_s": time_s,
        "path_length_m": float(info["path_length_m"]),
        "speed_m_s": float(info["path_length_m"]) / max(time_s, 1e-6),
        "trav_cost_s": float(info["pool_time_s"]),
        "collisions": float(info["collision_count"]),
        "fallen": bool(info["fallen"]),
        "trajectory": np.round(np.asarray(xy), 3).tolist(),
    }


def evaluate_planner(
    act: Callable[[np.ndarray], np.ndarray],
    profile: BenchmarkProfile,
    *,
    use_depth: bool,
    use_rgb: bool,
    encoders: dict[str, Any],
    scenes: Sequence[str] = TEST_SCENES,
    on_step: Callable[[], None] | None = None,
) -> dict[str, Any]:
    """Metrics per test scene: {'scenes': {scene: {metric: mean, 'episodes': [...]}}}."""
    from travdata.sim.planner_env import PlannerEnv

    out: dict[str, Any] = {}
    for scene in scenes:
        cfg = env_config(profile, scene, depth=use_depth, rgb=use_rgb, episode_s=profile.goal_timeout_s)
        env = FlatPlannerEnv(PlannerEnv(cfg, **encoders), use_depth=use_depth, use_rgb=use_rgb, on_step=on_step)
        episodes = [run_goal(env, goal, act) for goal in test_goals(scene, profile.eval_goals)]
        env.close()
        out[scene] = {m: float(np.mean([e[m] for e in episodes])) for m in METRICS}
        out[scene]["episodes"] = episodes
    return out


__all__ = ["METRICS", "evaluate_planner", "run_goal", "test_goals"]
