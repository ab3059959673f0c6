"""Scoring a trained planner on the test scenes, one paired episode per goal, with the paper's metrics and robust ones.

Paired design: in each test scene every arm and learner seed starts from the scene's start pose towards the
same goals, taken in order from the scene's fixed goal sequences (GOAL_SEEDS), and episode k of a scene is
reset with the same evaluation seed (`eval_seed`) for every arm. The simulator and the deterministic policy
draw no random numbers today, so the seed only pins any that a later change adds; it does not change results.
An episode ends on arrival (within 0.5 m), a fall, or after `goal_timeout_s`.

Per episode the stored record holds the raw measurements (time, path length, pool time, contact intervals,
start, goal, trajectory) and every metric of `METRIC_SPECS` derived from them by `episode_metrics`; the
results document's statistics are computed from these per-goal, per-seed values (`goal_tables`).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from travdata.eval.agents.loop import to_env_action
from travdata.eval.benchmark.envs import TEST_SCENES, env_config
from travdata.eval.benchmark.profile import BenchmarkProfile
from travdata.eval.planner import FlatPlannerEnv
from travdata.sim.planner_env import PlannerEnv
from travdata.sim.scene import GOAL_SEEDS, generate_scene

COLLISION_MERGE_S = 1.0
"""Contacts that start less than this long after the previous one ended count as one collision."""
EVAL_SEED_BASE = 50_000
"""Evaluation seeds: EVAL_SEED_BASE + 1000 * (index of the scene in TEST_SCENES) + goal index."""


@dataclass(frozen=True)
class Metric:
    """One per-episode metric: how it is computed and which way is better."""

    key: str
    label: str
    """Column heading with the unit."""
    higher_is_better: bool
    description: str
    paper: bool = False
    """One of the paper's three metrics (or success, which it does not report)."""


METRIC_SPECS: tuple[Metric, ...] = (
    Metric(
        "speed_m_s",
        "speed (m/s)",
        True,
        "path length / episode time over every episode, timed-out ones included; the paper's 'average speed' "
        "(Figs. 12-14, Sec. VI-D's 0.27 vs 0.23 m/s)",
        paper=True,
    ),
    Metric(
        "trav_cost_s",
        "trav. cost (s)",
        False,
        "seconds with the trunk over pool ground over every episode; the paper's ground-truth traversability "
        "cost (Figs. 11-14, Sec. VI-B's 2.23 vs 3.14 s)",
        paper=True,
    ),
    Metric(
        "collisions",
        "collisions",
        False,
        "separate contact episodes with obstacles, every new contact counted; the paper's number of collisions "
        "(Figs. 12-14)",
        paper=True,
    ),
    Metric("success", "success", True, "goal reached within the timeout (rate over goals)", paper=True),
    Metric(
        "trav_cost_success_s",
        "trav. cost, successes (s)",
        False,
        "seconds on pool ground, successful episodes only (paired: goals both arms reached)",
    ),
    Metric("trav_cost_per_m", "trav. cost per metre (s/m)", False, "seconds on pool ground per metre walked"),
    Metric(
        "speed_success_m_s",
        "speed, successes (m/s)",
        True,
        "path length / time, successful episodes only (paired: goals both arms reached)",
    ),
    Metric(
        "progress_speed_m_s",
        "progress speed (m/s)",
        True,
        "(straight-line distance start-goal minus the distance left at the end) / episode time: the "
        "straight-line distance over the time on a success, and no credit for wandering",
    ),
    Metric(
        "collisions_merged",
        "collisions, merged (1 s)",
        False,
        f"contact episodes with those starting < {COLLISION_MERGE_S:g} s after the previous one merged, so a robot "
        "pinned against an obstacle counts once (at the planner's 5 Hz)",
    ),
)
"""Every metric, the paper's first."""
METRIC_BY_KEY = {m.key: m for m in METRIC_SPECS}
METRICS = tuple(m.key for m in METRIC_SPECS)
"""Per-scene metrics, each the mean over the scene's goal episodes where it is defined."""
PAPER_METRICS = tuple(m.key for m in METRIC_SPECS if m.paper)
ROBUST_FORMS: dict[str, tuple[str, ...]] = {
    "speed_m_s": ("speed_success_m_s", "progress_speed_m_s"),
    "trav_cost_s": ("trav_cost_success_s", "trav_cost_per_m"),
    "collisions": ("collisions_merged",),
}
"""The paper's metric -> its robust forms (reported beside it for every claim)."""


def eval_seed(scene: str, goal_index: int) -> int:
    """The reset seed of evaluation episode `goal_index` in `scene`, the same for every arm and learner seed."""
    return EVAL_SEED_BASE + 1000 * TEST_SCENES.index(scene) + goal_index


def test_goals(scene: str, n: int) -> list[tuple[float, float]]:
    """The first `n` goals of `scene`'s goal sequences, sequence after sequence."""

    goals: list[tuple[float, float]] = []
    for k in range(len(GOAL_SEEDS)):
        goals.extend(generate_scene(scene, None, k).goals)
        if len(goals) >= n:
            break
    if len(goals) < n:
        reps = -(-n // len(goals))
        goals = (goals * reps)[:n]
    return goals[:n]


def merged_collisions(contacts_s: Iterable[Sequence[float]], gap_s: float = COLLISION_MERGE_S) -> int:
    """Number of collisions when contact intervals [(start_s, end_s), ...] closer than `gap_s` count as one."""
    count, last_end = 0, -math.inf
    for start, end in sorted((float(a), float(b)) for a, b in contacts_s):
        if start - last_end >= gap_s:
            count += 1
        last_end = max(last_end, end)
    return count


def episode_metrics(ep: dict[str, Any]) -> dict[str, float | None]:
    """Every metric of METRIC_SPECS for one stored episode record (None where undefined).

    Works on records written before the robust metrics existed: the start falls back to the trajectory's
    first point, and `collisions_merged` is None without the per-step contact intervals (`contacts_s`).
    """
    success = float(ep["success"]) >= 0.5
    time_s = max(float(ep["time_s"]), 1e-6)
    path_m = float(ep["path_length_m"])
    goal = np.asarray(ep["goal"], float)
    traj = np.asarray(ep["trajectory"], float).reshape(-1, 2)
    start = np.asarray(ep.get("start", traj[0]), float)[:2]
    end = traj[-1]
    progress_m = float(np.hypot(*(goal - start)) - np.hypot(*(goal - end)))
    contacts = ep.get("contacts_s")
    speed = path_m / time_s
    cost = float(ep["trav_cost_s"])
    return {
        "speed_m_s": speed,
        "trav_cost_s": cost,
        "collisions": float(ep["collisions"]),
        "success": float(success),
        "trav_cost_success_s": cost if success else None,
        "trav_cost_per_m": cost / path_m if path_m > 1e-3 else None,
        "speed_success_m_s": speed if success else None,
        "progress_speed_m_s": progress_m / time_s,
        "collisions_merged": None if contacts is None else float(merged_collisions(contacts)),
    }


def scene_means(episodes: Sequence[dict[str, Any]]) -> dict[str, float | None]:
    """Each metric's mean over the episodes where it is defined (None where it is defined for none)."""
    per_ep = [episode_metrics(ep) for ep in episodes]
    out: dict[str, float | None] = {}
    for m in METRICS:
        vals = [v[m] for v in per_ep if v[m] is not None]
        out[m] = float(np.mean(vals)) if vals else None
    return out


def run_goal(
    env: FlatPlannerEnv,
    goal: tuple[float, float],
    act: Callable[[np.ndarray], np.ndarray],
    *,
    seed: int | None = None,
) -> dict[str, Any]:
    """One evaluation episode towards `goal` reset with `seed`; returns its record (see `episode_metrics`)."""

    inner = env.unwrapped
    spec = dataclasses.replace(inner.scene, goals=(tuple(goal),))
    inner.scene = spec
    inner.world.scene = spec
    inner.world.goals = np.asarray(spec.goals, dtype=float)
    obs, info = env.reset(seed=seed, options={"keep_goals": True})
    xy = [np.asarray(info["xy"], float)]
    contacts: list[list[float]] = []
    t_prev = float(info["time_s"])
    done = False
    while not done:
        obs, _, term, trunc, info = env.step(to_env_action(act(obs), env.action_space))
        xy.append(np.asarray(info["xy"], float))
        t_now = float(info["time_s"])
        if info["collided_any"]:
            # One interval per planner step in contact; consecutive steps join into one interval.
            if contacts and abs(contacts[-1][1] - t_prev) < 1e-9:
                contacts[-1][1] = t_now
            else:
                contacts.append([t_prev, t_now])
        t_prev = t_now
        done = term or trunc
    time_s = float(info["time_s"])
    record: dict[str, Any] = {
        "goal": [float(goal[0]), float(goal[1])],
        "start": [float(v) for v in inner.scene.start[:2]],
        "eval_seed": seed,
        "success": float(info["goals_reached"] >= 1),
        "time_s": time_s,
        "path_length_m": float(info["path_length_m"]),
        "speed_m_s": float(info["path_length_m"]) / max(time_s, 1e-6),
        "trav_cost_s": float(info["pool_time_s"]),
        "collisions": float(info["collision_count"]),
        "contacts_s": [[round(a, 3), round(b, 3)] for a, b in contacts],
        "fallen": bool(info["fallen"]),
        "trajectory": np.round(np.asarray(xy), 3).tolist(),
    }
    record.update(episode_metrics(record))
    return record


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
    """Metrics per test scene: {scene: {metric: mean over goals (None if undefined), 'episodes': [...]}}.

    Episode k of a scene goes to goal k of `test_goals` and is reset with `eval_seed(scene, k)`.
    """

    out: dict[str, Any] = {}
    for scene in scenes:
        cfg = env_config(profile, scene, depth=use_depth, rgb=use_rgb, episode_s=profile.goal_timeout_s)
        env = FlatPlannerEnv(PlannerEnv(cfg, **encoders), use_depth=use_depth, use_rgb=use_rgb, on_step=on_step)
        episodes = []
        for k, goal in enumerate(test_goals(scene, profile.eval_goals)):
            episodes.append({"goal_index": k, **run_goal(env, goal, act, seed=eval_seed(scene, k))})
        env.close()
        out[scene] = {**scene_means(episodes), "episodes": episodes}
    return out


def evaluation_design(profile: BenchmarkProfile, scenes: Sequence[str] = TEST_SCENES) -> dict[str, Any]:
    """The paired design every arm faces: per scene the start, the goals and the evaluation seeds."""

    out: dict[str, Any] = {}
    for scene in scenes:
        goals = test_goals(scene, profile.eval_goals)
        out[scene] = {
            "start": [float(v) for v in generate_scene(scene).start[:2]],
            "goals": [[float(g[0]), float(g[1])] for g in goals],
            "eval_seeds": [eval_seed(scene, k) for k in range(len(goals))],
            "timeout_s": float(profile.goal_timeout_s),
        }
    return out


@dataclass(frozen=True)
class GoalTable:
    """One arm's per-seed, per-goal values of one metric in one scene (NaN where undefined or missing)."""

    seeds: tuple[int, ...]
    values: np.ndarray
    """(seeds, goals), in seed order and the scene's goal order."""


def goal_tables(doc: dict[str, Any]) -> dict[str, dict[str, dict[str, dict[str, GoalTable]]]]:
    """study -> arm -> scene -> metric -> GoalTable, from every run of the results document.

    Episodes are aligned by goal index (falling back to their order in older records), so arms line up
    goal by goal; a goal a run lacks stays NaN.
    """
    raw: dict = {}
    for run in doc["runs"]:
        seed = int(run["spec"]["seed"])
        for cell in run["cells"]:
            for scene, res in run["scenes"].items():
                per_goal = {int(ep.get("goal_index", k)): episode_metrics(ep) for k, ep in enumerate(res["episodes"])}
                raw.setdefault(cell["study"], {}).setdefault(cell["arm"], {}).setdefault(scene, {})[seed] = per_goal
    out: dict = {}
    for study, arms in raw.items():
        for arm, scenes in arms.items():
            for scene, by_seed in scenes.items():
                seeds = tuple(sorted(by_seed))
                n_goals = 1 + max(k for s in seeds for k in by_seed[s])
                for m in METRICS:
                    values = np.full((len(seeds), n_goals), np.nan)
                    for i, s in enumerate(seeds):
                        for k, v in by_seed[s].items():
                            if v[m] is not None:
                                values[i, k] = v[m]
                    out.setdefault(study, {}).setdefault(arm, {}).setdefault(scene, {})[m] = GoalTable(seeds, values)
    return out


def missing_metrics(doc: dict[str, Any]) -> list[str]:
    """Metrics some stored run cannot give (its episodes predate the data they need), with the runs."""
    notes = []
    lacking = sorted(
        run["run_id"]
        for run in doc["runs"]
        if any("contacts_s" not in ep for res in run["scenes"].values() for ep in res["episodes"])
    )
    if lacking:
        notes.append(
            f"collisions_merged: {len(lacking)} stored run(s) lack per-step contact intervals (evaluated before "
            f"they were recorded): {', '.join(lacking)}; rerun their evaluation to get it"
        )
    return notes


__all__ = [
    "COLLISION_MERGE_S",
    "METRICS",
    "METRIC_BY_KEY",
    "METRIC_SPECS",
    "PAPER_METRICS",
    "ROBUST_FORMS",
    "GoalTable",
    "Metric",
    "episode_metrics",
    "eval_seed",
    "evaluate_planner",
    "evaluation_design",
    "goal_tables",
    "merged_collisions",
    "missing_metrics",
    "run_goal",
    "scene_means",
    "test_goals",
]
