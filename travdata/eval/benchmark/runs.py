"""Stage 4: train one compared method on one study cell and seed, then score it on the test scenes.

A run is a `RunSpec` (method, inputs, data source, estimator, seed, profile, and the Stage-2/3 artifact
paths) and `run_job(spec, run_dir, queue)` is a top-level function, so runs go to a process pool or to Ray
unchanged. Every method trains with travdata.eval.planner's chunked loop, checkpointed after each
learning-curve chunk: the online methods (RLPD, SAC, SAC + BC) collect the same online budget in the
training scene with r_terrain from the same estimator that relabelled the offline data; BC takes gradient
steps on the offline (observation, action) pairs only. At the budget fractions and at the end the learner
is scored on the test scenes.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch.utils.tensorboard import SummaryWriter

from travdata.errors import ConfigError
from travdata.eval.agents import (
    BCConfig,
    Learner,
    MixedSampler,
    ReplayBuffer,
    SACConfig,
    make_learner,
    rlpd,
    sac,
    sac_bc,
)
from travdata.eval.agents.config import config_to_dict
from travdata.eval.benchmark.adapters import OnlineTerrainCost, embed_env_encoders
from travdata.eval.benchmark.envs import TEST_SCENES, TRAIN_GOALS, TRAIN_SCENE, env_config
from travdata.eval.benchmark.evaluation import evaluate_planner
from travdata.eval.benchmark.profile import BenchmarkProfile, budget_chunks
from travdata.eval.benchmark.progress import RunProgress
from travdata.eval.benchmark.run_spec import INPUTS, METHODS, RunSpec
from travdata.eval.benchmark.stats.budgets import BUDGET_KEY
from travdata.eval.encoders import load_encoder
from travdata.eval.planner import (
    DatasetEmbeddings,
    FlatPlannerEnv,
    GradientSteps,
    OnlineSteps,
    PlannerActionBounds,
    chunk_ends,
    chunks,
    history_embeddings,
    load_state,
    offline_buffer,
    read_planner_columns,
    train_in_chunks,
)
from travdata.label.estimator_file import load_estimator
from travdata.sim.planner_env import PLANNER_HZ, PlannerEnv

RESULT_FILE = "result.json"
CHECKPOINT_DIR = "checkpoint"
"""Inside a run folder: the state after the last finished learning-curve chunk (removed when the run ends)."""
TENSORBOARD_RUN_DIR = "tensorboard"
"""Inside a run folder: the learning curve and the test-scene metrics as TensorBoard event files."""
SECONDS_KEY = "seconds"
"""In a result and its checkpoint: the run's training and scoring time, summed over its resumed calls."""
RESUMES_KEY = "resumes"
"""In a result and its checkpoint: how often the run was resumed from a checkpoint (0: it ran in one call)."""


def learner_config(method: str, profile: BenchmarkProfile, seed: int) -> SACConfig | BCConfig:
    """The learner config of `method` at the profile's sizes (RLPD with DroQ critics as in the paper).

    RLPD's critic ensemble is `profile.rlpd_critics` wide (2 of them in every TD target). The controls are
    config deltas: `rlpd_no_offline` is RLPD's config with no offline samples; `sac_rlpd_critic` is vanilla
    SAC's (target entropy -|A|, no offline data) with RLPD's critic (LayerNorm, dropout 0.01, same ensemble).
    """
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


def offline_arrays(spec: RunSpec) -> ReplayBuffer:
    """The offline replay buffer of the run's cell (embeddings stacked like the env's frame history)."""
    profile = spec.profile
    columns = read_planner_columns(spec.relabelled)
    emb = DatasetEmbeddings.load(spec.embeddings)
    parts = []
    if spec.uses_depth:
        parts.append(history_embeddings(emb.depth, columns.episode_index, columns.frame_index, profile.frames))
    if spec.uses_rgb:
        parts.append(history_embeddings(emb.rgb, columns.episode_index, columns.frame_index, profile.frames))
    return offline_buffer(columns, PlannerActionBounds(tuple(profile.max_delta)), np.concatenate(parts, axis=1))


def _encoders(spec: RunSpec) -> dict[str, Any]:
    rgb = load_encoder(spec.rgb_encoder) if spec.uses_rgb else None
    return embed_env_encoders(load_encoder(spec.depth_encoder), rgb)


def train_units(spec: RunSpec) -> int:
    """Training budget of a run: gradient steps for BC, environment steps for the online methods."""
    return spec.profile.bc_steps if spec.method == "bc" else spec.profile.online_steps


def run_budget(spec: RunSpec) -> int:
    """Progress units of a run: training units (train_units) + learning-curve and test-scene episode steps."""
    profile = spec.profile
    eval_steps = len(TEST_SCENES) * profile.eval_goals * round(profile.goal_timeout_s * PLANNER_HZ)
    curve = profile.curve_points * round(profile.curve_episode_s * PLANNER_HZ)
    return train_units(spec) + curve + eval_steps * (1 + len(profile.budget_fractions))


def run_job(spec: RunSpec, run_dir: str, queue: Any = None) -> dict[str, Any]:
    """Train and evaluate one run; writes run_dir/result.json (and the learner checkpoint) and returns it.

    An interrupted run resumes from run_dir's checkpoint (its last finished learning-curve chunk) and ends
    with the result an uninterrupted run gives. `queue` gets the run's ProgressEvents (progress.RunProgress).
    """
    torch.set_num_threads(1)
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    t0 = time.perf_counter()
    run_dir_p = Path(run_dir)
    run_dir_p.mkdir(parents=True, exist_ok=True)
    profile, method, seed = spec.profile, spec.method, spec.seed
    use_depth, use_rgb = spec.uses_depth, spec.uses_rgb
    progress = RunProgress(spec.run_id, run_budget(spec), queue)
    offline = offline_arrays(spec)
    encoders = _encoders(spec)
    config = learner_config(method, profile, seed)
    learner: Learner = make_learner(config, offline.obs_dim, 3, device=spec.device)
    cost = OnlineTerrainCost(load_estimator(spec.estimator_file).estimator)
    curve_cfg = env_config(profile, TRAIN_SCENE, depth=use_depth, rgb=use_rgb, episode_s=profile.curve_episode_s)
    eval_env = FlatPlannerEnv(
        PlannerEnv(curve_cfg, terrain_cost=cost, **encoders),
        use_depth=use_depth,
        use_rgb=use_rgb,
        on_step=progress.step,
    )
    ckpt = run_dir_p / CHECKPOINT_DIR
    ends = chunk_ends(train_units(spec), profile.curve_points)
    at_budget = budget_chunks(profile)
    budget_scenes: list[dict[str, Any]] = []

    def policy(obs: np.ndarray) -> np.ndarray:
        return learner.act(obs.astype(np.float32), deterministic=True)

    earlier_seconds, resumes = 0.0, 0

    def elapsed() -> float:
        """The run's seconds so far: the earlier calls' (up to their last checkpoint) and this one's."""
        return earlier_seconds + time.perf_counter() - t0

    def score_at_budget(finished: int) -> dict[str, Any]:
        """After `finished` chunks: at a budget fraction, score the learner on the test scenes as at the end."""
        if finished in at_budget:
            scenes = evaluate_planner(
                policy, profile, use_depth=use_depth, use_rgb=use_rgb, encoders=encoders, on_step=progress.step
            )
            budget_scenes.append({"fraction": at_budget[finished], "steps": ends[finished - 1], "scenes": scenes})
        return {BUDGET_KEY: budget_scenes, SECONDS_KEY: elapsed(), RESUMES_KEY: resumes}

    state = load_state(ckpt, spec.device)
    if state is not None:
        learner = state.learner
        budget_scenes[:] = state.extra.get(BUDGET_KEY, [])
        # The run's time so far, up to its last checkpoint (what ran after it is lost and redone).
        earlier_seconds = float(state.extra.get(SECONDS_KEY, 0.0))
        resumes = int(state.extra.get(RESUMES_KEY, 0)) + 1
    env: FlatPlannerEnv | None = None
    steps: GradientSteps | OnlineSteps
    if method == "bc":
        steps = GradientSteps(eval_env, profile.batch, seed, on_update=progress.step)
        sampler = MixedSampler(offline, None, 1.0, seed, device=spec.device)
        if state is not None:
            progress.step(sum(n for _, n in chunks(profile.bc_steps, profile.curve_points)[: state.chunk]))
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
        if state is not None and state.online is not None:
            online = state.online
        steps = OnlineSteps(env, eval_env, online, profile.start_steps, seed)
        assert isinstance(config, SACConfig)
        sampler = MixedSampler(
            offline if config.offline_ratio > 0 else None, online, config.offline_ratio, seed, device=spec.device
        )
        if state is not None:
            progress.step(len(online) + state.chunk * round(profile.curve_episode_s * PLANNER_HZ))
    curve = train_in_chunks(
        steps,
        learner,
        sampler,
        total=train_units(spec),
        points=profile.curve_points,
        checkpoint=ckpt,
        resume=state,
        after_chunk=score_at_budget,
    )
    if env is not None:
        env.close()
    eval_env.close()
    learner.save(run_dir_p / "learner")
    scenes = evaluate_planner(
        policy, profile, use_depth=use_depth, use_rgb=use_rgb, encoders=encoders, on_step=progress.step
    )
    result = {
        "run_id": spec.run_id,
        "spec": spec.to_dict(with_profile=False),
        "learner_config": config_to_dict(config),
        "offline_transitions": len(offline),
        "obs_dim": offline.obs_dim,
        "curve": [{k: float(v) for k, v in point.items()} for point in curve],
        "scenes": scenes,
        BUDGET_KEY: budget_scenes,
        SECONDS_KEY: elapsed(),
        RESUMES_KEY: resumes,
    }
    tmp = run_dir_p / (RESULT_FILE + ".tmp")
    tmp.write_text(json.dumps(result))
    tmp.replace(run_dir_p / RESULT_FILE)
    shutil.rmtree(ckpt, ignore_errors=True)
    write_tensorboard(result, run_dir_p / TENSORBOARD_RUN_DIR)
    progress.finish()
    return result


def write_tensorboard(result: dict[str, Any], log_dir: Path) -> Path:
    """TensorBoard event files of one run: every learning-curve key (charts/, eval/, losses/ as in result.json)
    at its point's x (environment steps; gradient steps for BC), and each test scene's metric means as
    test/<scene>/<metric> at every budget evaluation's x and at the last point. Written to a sibling folder
    first, then renamed into place."""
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


__all__ = [
    "BUDGET_KEY",
    "CHECKPOINT_DIR",
    "INPUTS",
    "METHODS",
    "RESULT_FILE",
    "RESUMES_KEY",
    "SECONDS_KEY",
    "TENSORBOARD_RUN_DIR",
    "learner_config",
    "offline_arrays",
    "run_budget",
    "run_job",
    "train_units",
    "write_tensorboard",
]
