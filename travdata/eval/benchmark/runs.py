"""Stage 4: train one compared method on one study cell and seed, then score it on the test scenes.

A run is a JSON-ready spec (method, inputs, data source, estimator, seed, profile, and the Stage-2/3
artifact paths) and `run_job(spec, run_dir, queue)` is a top-level function, so runs go to a process pool
or to Ray unchanged. Online methods (RLPD, SAC, SAC + BC) share `run_online` and the same online budget
in the training scene with r_terrain from the same estimator that relabelled the offline data; BC trains
on the offline (observation, action) pairs only.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np

from travdata.errors import ConfigError
from travdata.eval.benchmark import resume
from travdata.eval.benchmark.profile import BenchmarkProfile, budget_chunks
from travdata.eval.benchmark.stats.budgets import BUDGET_KEY

METHODS = ("rlpd", "sac", "sac_bc", "bc", "rlpd_no_offline", "sac_rlpd_critic")
"""The compared learners (the paper's Ours = RLPD, vanilla SAC, SAC with BC loss, BC) and the two controls
(studies.CONTROL_METHODS)."""
INPUTS = {"rgbd": (True, True), "depth": (True, False), "rgb": (False, True)}
"""Inputs arm -> (uses depth embeddings, uses colour embeddings)."""
RESULT_FILE = "result.json"
CHECKPOINT_DIR = "checkpoint"
"""Inside a run folder: the state after the last finished learning-curve chunk (removed when the run ends)."""
TENSORBOARD_RUN_DIR = "tensorboard"
"""Inside a run folder: the learning curve and the test-scene metrics as TensorBoard event files."""


def learner_config(method: str, profile: BenchmarkProfile, seed: int):
    """The learner config of `method` at the profile's sizes (RLPD with DroQ critics as in the paper).

    RLPD's critic ensemble is `profile.rlpd_critics` wide (2 of them in every TD target). The controls are
    config deltas: `rlpd_no_offline` is RLPD's config with no offline samples; `sac_rlpd_critic` is vanilla
    SAC's (target entropy -|A|, no offline data) with RLPD's critic (LayerNorm, dropout 0.01, same ensemble).
    """
    from travdata.eval.agents import BCConfig, rlpd, sac, sac_bc

    common = {"hidden_dims": profile.hidden, "batch_size": profile.batch, "seed": seed}
    rlpd_critic = {"critic_layer_norm": True, "critic_dropout": 0.01, "num_qs": profile.rlpd_critics}
    if method == "rlpd":
        return rlpd(utd_ratio=profile.utd, **rlpd_critic, **common)
    if method == "rlpd_no_offline":
        return rlpd(utd_ratio=profile.utd, offline_ratio=0.0, **rlpd_critic, **common)
    if method == "sac_rlpd_critic":
        return sac(utd_ratio=profile.utd, **rlpd_critic, **common)
    if method == "sac":
        return sac(utd_ratio=profile.utd, **common)
    if method == "sac_bc":
        return sac_bc(utd_ratio=profile.utd, **common)
    if method == "bc":
        return BCConfig(**common)
    raise ConfigError(f"unknown method {method!r}; choose one of {METHODS}")


def offline_arrays(spec: dict[str, Any], profile: BenchmarkProfile):
    """The offline replay buffer of the run's cell (embeddings stacked like the env's frame history)."""
    from travdata.eval.agents import PlannerActionBounds, offline_buffer, read_planner_columns
    from travdata.eval.benchmark.offline_data import REPO_ID, stacked

    columns = read_planner_columns(REPO_ID, Path(spec["relabelled"]))
    emb = np.load(spec["embeddings"])
    use_depth, use_rgb = INPUTS[spec["inputs"]]
    parts = []
    if use_depth:
        parts.append(stacked(emb["depth"], columns.episode_index, columns.frame_index, profile.frames))
    if use_rgb:
        parts.append(stacked(emb["rgb"], columns.episode_index, columns.frame_index, profile.frames))
    return offline_buffer(columns, PlannerActionBounds(tuple(profile.max_delta)), np.concatenate(parts, axis=1))


def _encoders(spec: dict[str, Any]) -> dict[str, Any]:
    from travdata.eval.benchmark.adapters import embed_env_encoders
    from travdata.eval.encoders import load_encoder

    use_rgb = INPUTS[spec["inputs"]][1]
    rgb = load_encoder(Path(spec["rgb_encoder"])) if use_rgb else None
    return embed_env_encoders(load_encoder(Path(spec["depth_encoder"])), rgb)


class _Progress:
    """Sends (run id, completed, total) to the driver's queue at most every few steps."""

    def __init__(self, run_id: str, total: int, queue: Any) -> None:
        self.run_id, self.total, self.queue, self.done = run_id, total, queue, 0

    def step(self, n: int = 1) -> None:
        self.done += n
        if self.queue is not None and (self.done % 10 == 0 or self.done >= self.total):
            self.queue.put((self.run_id, self.done, self.total))


def run_budget(spec: dict[str, Any], profile: BenchmarkProfile) -> int:
    """Progress units of a run: environment steps (training + curve + evaluation) or BC gradient steps."""
    from travdata.eval.benchmark.envs import TEST_SCENES

    eval_steps = len(TEST_SCENES) * profile.eval_goals * round(profile.goal_timeout_s * 5)
    curve = profile.curve_points * round(profile.curve_episode_s * 5)
    train = profile.bc_steps if spec["method"] == "bc" else profile.online_steps
    return train + curve + eval_steps * (1 + len(profile.budget_fractions))


def run_job(spec: dict[str, Any], run_dir: str, queue: Any = None) -> dict[str, Any]:
    """Train and evaluate one run; writes run_dir/result.json (and the learner checkpoint) and returns it."""
    import torch

    from travdata.eval.agents import MixedSampler, ReplayBuffer, evaluate, make_learner
    from travdata.eval.benchmark.adapters import FlatPlannerEnv, OnlineTerrainCost
    from travdata.eval.benchmark.envs import TRAIN_GOALS, TRAIN_SCENE, env_config
    from travdata.eval.benchmark.evaluation import evaluate_planner
    from travdata.label.estimator_file import load_estimator
    from travdata.sim.planner_env import PlannerEnv

    torch.set_num_threads(1)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    t0 = time.perf_counter()
    run_dir_p = Path(run_dir)
    run_dir_p.mkdir(parents=True, exist_ok=True)
    profile = BenchmarkProfile(**_profile_fields(spec["profile"]))
    method, seed = spec["method"], int(spec["seed"])
    use_depth, use_rgb = INPUTS[spec["inputs"]]
    progress = _Progress(spec["run_id"], run_budget(spec, profile), queue)
    offline = offline_arrays(spec, profile)
    encoders = _encoders(spec)
    config = learner_config(method, profile, seed)
    device = spec.get("device", "cpu")
    learner = make_learner(config, offline.obs_dim, 3, device=device)
    cost = OnlineTerrainCost(load_estimator(Path(spec["estimator_file"])).estimator)
    curve_cfg = env_config(profile, TRAIN_SCENE, depth=use_depth, rgb=use_rgb, episode_s=profile.curve_episode_s)
    eval_env = FlatPlannerEnv(
        PlannerEnv(curve_cfg, terrain_cost=cost, **encoders),
        use_depth=use_depth,
        use_rgb=use_rgb,
        on_step=progress.step,
    )
    ckpt = run_dir_p / CHECKPOINT_DIR
    policy = lambda o: learner.act(o.astype(np.float32), deterministic=True)  # noqa: E731
    train_steps = profile.bc_steps if method == "bc" else profile.online_steps
    chunk_ends = [first + n for first, n in resume.chunks(train_steps, profile.curve_points)]
    at_budget = budget_chunks(profile)
    budget_scenes: list[dict[str, Any]] = []

    def score_at_budget(finished: int) -> dict[str, Any]:
        """After `finished` chunks: at a budget fraction, score the learner on the test scenes as at the end."""
        if finished in at_budget:
            scenes = evaluate_planner(
                policy, profile, use_depth=use_depth, use_rgb=use_rgb, encoders=encoders, on_step=progress.step
            )
            budget_scenes.append({"fraction": at_budget[finished], "steps": chunk_ends[finished - 1], "scenes": scenes})
        return {BUDGET_KEY: budget_scenes}

    if method == "bc":
        sampler = MixedSampler(offline, None, 1.0, seed, device=device)
        state = resume.load_state(ckpt, device)
        curve, start_chunk = [], 0
        if state is not None:
            learner, curve, start_chunk = state["learner"], state["curve"], state["chunk"]
            budget_scenes[:] = state["extra"].get(BUDGET_KEY, [])
            sampler.set_rng_state(state["sampler_rng"])
            progress.step(sum(n for _, n in resume.chunks(profile.bc_steps, profile.curve_points)[:start_chunk]))
        for i, (first, n) in enumerate(resume.chunks(profile.bc_steps, profile.curve_points)):
            if i < start_chunk:
                continue
            metrics: dict[str, float] = {}
            for _ in range(n):
                metrics = learner.update(sampler.sample(profile.batch))
                progress.step()
            result = evaluate(eval_env, policy, 1, seed=10_000 + seed)
            curve.append({"charts/env_steps": 0.0, "charts/updates": float(first + n), **result, **metrics})
            resume.save_state(ckpt, learner, None, sampler, curve, i + 1, 0, extra=score_at_budget(i + 1))
    else:
        train_cfg = env_config(profile, TRAIN_SCENE, depth=use_depth, rgb=use_rgb)
        env = FlatPlannerEnv(
            PlannerEnv(train_cfg, terrain_cost=cost, **encoders),
            use_depth=use_depth,
            use_rgb=use_rgb,
            goal_indices=TRAIN_GOALS,
            on_step=progress.step,
        )
        online = ReplayBuffer(offline.obs_dim, 3, profile.online_steps)
        curve, start_chunk = [], 0
        state = resume.load_state(ckpt, device)
        if state is not None:
            learner, online, curve, start_chunk = state["learner"], state["online"], state["curve"], state["chunk"]
            budget_scenes[:] = state["extra"].get(BUDGET_KEY, [])
            env.set_reset_count(state["resets"])
        sampler = MixedSampler(
            offline if config.offline_ratio > 0 else None, online, config.offline_ratio, seed, device=device
        )
        if state is not None:
            sampler.set_rng_state(state["sampler_rng"])
            progress.step(len(online) + start_chunk * round(profile.curve_episode_s * 5))
        # Training goes in chunks that end at the learning-curve points; after each, the learner, the online
        # buffer and the sampler are checkpointed, so an interrupted run resumes at its last point.
        resume.train_in_chunks(
            env,
            eval_env,
            learner,
            online,
            sampler,
            total_steps=profile.online_steps,
            start_steps=profile.start_steps,
            points=profile.curve_points,
            seed=seed,
            curve=curve,
            start_chunk=start_chunk,
            checkpoint=ckpt,
            after_chunk=score_at_budget,
        )
        env.close()
    eval_env.close()
    learner.save(run_dir_p / "learner")
    scenes = evaluate_planner(
        policy, profile, use_depth=use_depth, use_rgb=use_rgb, encoders=encoders, on_step=progress.step
    )
    result = {
        "run_id": spec["run_id"],
        "spec": {k: v for k, v in spec.items() if k != "profile"},
        "learner_config": _config_dict(config),
        "offline_transitions": len(offline),
        "obs_dim": offline.obs_dim,
        "curve": [{k: float(v) for k, v in point.items()} for point in curve],
        "scenes": scenes,
        BUDGET_KEY: budget_scenes,
        "seconds": time.perf_counter() - t0,
    }
    tmp = run_dir_p / (RESULT_FILE + ".tmp")
    tmp.write_text(json.dumps(result))
    tmp.replace(run_dir_p / RESULT_FILE)
    shutil.rmtree(ckpt, ignore_errors=True)
    write_tensorboard(result, run_dir_p / TENSORBOARD_RUN_DIR)
    if queue is not None:
        queue.put((spec["run_id"], progress.total, progress.total))
    return result


def write_tensorboard(result: dict[str, Any], log_dir: Path) -> Path:
    """TensorBoard event files of one run: every learning-curve key (charts/, eval/, losses/ as in result.json)
    at its point's x (environment steps; gradient steps for BC), and each test scene's metric means as
    test/<scene>/<metric> at every budget evaluation's x and at the last point. Written to a sibling folder
    first, then renamed into place."""
    from torch.utils.tensorboard import SummaryWriter

    log_dir = Path(log_dir)
    curve = result.get("curve") or []
    x_key = "charts/updates" if result.get("spec", {}).get("method") == "bc" else "charts/env_steps"
    tmp = log_dir.with_name(log_dir.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    writer = SummaryWriter(log_dir=str(tmp))
    step = 0
    for i, point in enumerate(curve):
        step = int(point.get(x_key, i))
        for key, value in point.items():
            writer.add_scalar(key, float(value), step)
    scored = [(int(b["steps"]), b["scenes"]) for b in result.get(BUDGET_KEY) or []]
    for x, scenes in [*scored, (step, result.get("scenes") or {})]:
        for scene, res in scenes.items():
            for key, value in res.items():
                if isinstance(value, int | float) and not isinstance(value, bool):
                    writer.add_scalar(f"test/{scene}/{key}", float(value), x)
    writer.close()
    shutil.rmtree(log_dir, ignore_errors=True)
    tmp.replace(log_dir)
    return log_dir


def _profile_fields(data: dict[str, Any]) -> dict[str, Any]:
    return {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}


def _config_dict(config: Any) -> dict[str, Any]:
    from travdata.eval.agents.config import config_to_dict

    return config_to_dict(config)


__all__ = [
    "BUDGET_KEY",
    "INPUTS",
    "METHODS",
    "RESULT_FILE",
    "TENSORBOARD_RUN_DIR",
    "learner_config",
    "offline_arrays",
    "run_budget",
    "run_job",
    "write_tensorboard",
]
