"""Stage 2: train the depth-only planner with travdata's SAC (its CNN learns from the critic loss).

Rewards r_goal, r_FoV and r_collision (no terrain term), as the paper's depth planner. The result is two
artifacts: the learner checkpoint (actor, critics and the image trunk) and the frozen depth encoder
phi_depth (a safetensors file) that every later planner embeds depth frames with. Both come from the
best-evaluated learning-curve chunk, not the last: SAC's evaluation return can fall late in training, and the
depth planner's logs are demonstrations for Stage 3.
"""

from __future__ import annotations

import tempfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import torch

from travdata.eval.agents import MixedSampler, ReplayBuffer, SACLearner, load_learner, sac
from travdata.eval.benchmark.envs import TRAIN_GOALS, TRAIN_SCENE, env_config
from travdata.eval.benchmark.profile import BenchmarkProfile
from travdata.eval.benchmark.store import digest
from travdata.eval.encoders import EncoderSpec, ImageStateEncoder, save_encoder
from travdata.eval.planner import (
    PLANNER_STATE_DIM,
    SCORE,
    FlatPlannerEnv,
    OnlineSteps,
    best_chunk,
    flatten_observation,
    load_best,
    load_state,
    train_in_chunks,
)
from travdata.sim.planner_env import PlannerEnv
from travdata.sim.scene import generate_scene

PLANNER_DIR = "planner"
"""Learner checkpoint folder inside the stage folder."""
DEPTH_ENCODER_FILE = "depth_encoder.safetensors"
"""The frozen phi_depth artifact inside the stage folder."""
MAX_DEPTH_M = 6.0
"""Depth beyond this reads as this far to the encoder."""


def depth_spec(profile: BenchmarkProfile) -> EncoderSpec:
    """The depth encoder's EncoderSpec for `profile`."""
    return EncoderSpec("depth", profile.image_size, profile.embed_dim, profile.channels, MAX_DEPTH_M)


def stage_key(profile: BenchmarkProfile, seed: int) -> dict[str, Any]:
    """Everything Stage 2's result depends on."""
    p = profile.to_dict()
    fields = (
        "camera_width",
        "camera_height",
        "frames",
        "image_size",
        "embed_dim",
        "channels",
        "max_delta",
        "train_episode_s",
        "depth_steps",
        "depth_start_steps",
        "depth_batch",
        "hidden",
        "curve_points",
        "curve_episode_s",
    )
    # version 2: training in resumable chunks that end at the learning-curve points.
    # version 3: the best-evaluated chunk's learner is kept, not the last.
    return {
        "stage": "depth_planner",
        "version": 3,
        "seed": seed,
        "scene": scene_digest(),
        "max_depth_m": MAX_DEPTH_M,  # the depth encoder's far clip: a code constant, so in the key by hand
        **{k: p[k] for k in fields},
    }


def scene_digest() -> str:
    """SHA-256 of the training scene's specs for the goal sequences Stage 2 trains and evaluates on.

    In the key, so a change of the generated scene (layout, pool friction, goals) changes the stage.
    """
    specs = {str(k): generate_scene(TRAIN_SCENE, None, k).to_dict() for k in sorted({*TRAIN_GOALS, 0})}
    return digest(specs)


def train_depth_planner(
    out: Path,
    profile: BenchmarkProfile,
    seed: int,
    on_step: Callable[[], None] | None = None,
    device: str = "cpu",
    resume_dir: Path | None = None,
) -> dict[str, Any]:
    """Train the depth planner online in the training scene; write its artifacts into `out`.

    With `resume_dir`, the state after every learning-curve chunk is kept there, and a call that finds one
    continues from it (a long CPU run survives interruptions); the caller removes it once the stage is done.
    Without `resume_dir` the state goes to a temporary folder (it also holds the best learner so far).
    Returns the learning curve (one dict per evaluation) and which chunk was kept, for the stage marker.
    """
    torch.manual_seed(seed)
    trunk = ImageStateEncoder(depth_spec(profile), profile.frames, PLANNER_STATE_DIM)
    config = sac(hidden_dims=profile.hidden, batch_size=profile.depth_batch, seed=seed)
    learner: Any = SACLearner(trunk.obs_dim, 3, config, device, encoder=trunk)
    online = ReplayBuffer(trunk.obs_dim, 3, profile.depth_steps)
    scratch = tempfile.TemporaryDirectory(prefix="travdata-depth-") if resume_dir is None else None
    ckpt = Path(resume_dir) if resume_dir is not None else Path(scratch.name) / "state"
    state = load_state(ckpt, device)
    if state is not None:
        learner, online = state.learner, state.online
        trunk = learner.encoder
    cfg = env_config(profile, TRAIN_SCENE, terrain=False)
    env = FlatPlannerEnv(PlannerEnv(cfg), depth_trunk=trunk, goal_indices=TRAIN_GOALS, on_step=on_step)
    eval_cfg = env_config(profile, TRAIN_SCENE, terrain=False, episode_s=profile.curve_episode_s)
    eval_env = FlatPlannerEnv(PlannerEnv(eval_cfg), depth_trunk=trunk, goal_indices=(0,))
    sampler = MixedSampler(None, online, 0.0, seed, device=device)
    if state is not None and on_step is not None:
        for _ in range(len(online)):
            on_step()
    curve = train_in_chunks(
        OnlineSteps(env, eval_env, online, profile.depth_start_steps, seed),
        learner,
        sampler,
        total=profile.depth_steps,
        points=profile.curve_points,
        checkpoint=ckpt,
        resume=state,
        keep_best=True,
    )
    env.close()
    eval_env.close()
    best = load_best(ckpt, device)
    best = learner if best is None else best
    if scratch is not None:
        scratch.cleanup()
    best.save(out / PLANNER_DIR)
    assert best.encoder is not None
    encoder_digest = save_encoder(out / DEPTH_ENCODER_FILE, best.encoder.conv)
    kept = best_chunk(curve)
    return {
        "curve": curve,
        "kept_chunk": kept,
        "kept_eval_return": curve[kept][SCORE],
        "depth_encoder_digest": encoder_digest,
    }


class DepthPlannerPolicy:
    """The trained depth planner as a `PlannerPolicy` for recording: observation dict -> command change."""

    def __init__(self, stage_dir: Path, profile: BenchmarkProfile) -> None:
        self.learner = load_learner(Path(stage_dir) / PLANNER_DIR)  # on the CPU: recording runs there
        self.trunk = self.learner.encoder  # type: ignore[attr-defined]
        self.max_delta = np.asarray(profile.max_delta, np.float32)

    def __call__(self, observation: Mapping[str, np.ndarray]) -> np.ndarray:
        flat = flatten_observation(dict(observation), self.max_delta, True, False, self.trunk)
        return self.learner.act(flat, deterministic=True) * self.max_delta


__all__ = [
    "DEPTH_ENCODER_FILE",
    "PLANNER_DIR",
    "DepthPlannerPolicy",
    "depth_spec",
    "scene_digest",
    "stage_key",
    "train_depth_planner",
]
