"""Builders for the label tests: small synthetic critics, estimator files and LeRobot datasets made here."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

os.environ.setdefault("OMP_NUM_THREADS", "1")

import torch

from travdata.io import features as F
from travdata.io.critic_obs import default_critic_spec
from travdata.label.compose import Gains
from travdata.label.estimator_file import EstimatorFile
from travdata.label.network import mlp_init

torch.set_num_threads(1)

STAND = np.array([-0.1, 0.8, -1.5, 0.1, 0.8, -1.5, -0.1, 1.0, -1.5, 0.1, 1.0, -1.5])
"""A standing pose for the synthetic 12-joint robot (rad)."""
FPS = 10
VIDEO_SHAPE = (48, 64, 3)
"""Small but above the size where LeRobot's AV1 encoder crashes (16x16 raises SIGFPE)."""


def contract_features(with_video: bool = True) -> dict:
    """LeRobot feature dict of the travdata dataset contract (numeric features, optional tiny RGB video)."""

    def vec(n):
        return {"dtype": "float32", "shape": (n,), "names": None}

    feats = {
        F.VELOCITY: vec(3),
        F.POSE: vec(3),
        F.GOAL: vec(2),
        F.ACTION: vec(3),
        F.IMU_ANGULAR_VELOCITY: vec(3),
        F.IMU_LINEAR_ACCELERATION: vec(3),
        F.IMU_ORIENTATION: vec(4),
        F.JOINT_POSITION: vec(12),
        F.JOINT_VELOCITY: vec(12),
        F.LOCO_JOINT_TARGETS: vec(12),
        F.LOCO_GAIT_PHASE: vec(1),
        F.GT_FRICTION: vec(1),
        F.GT_ON_POOL: vec(1),
        F.GT_COLLISION: vec(1),
    }
    if with_video:
        feats[F.RGB] = {"dtype": "video", "shape": VIDEO_SHAPE, "names": ["height", "width", "channels"]}
    return feats


def synthetic_frames(n: int, rng: np.random.Generator, pool: np.ndarray) -> dict[str, np.ndarray]:
    """n frames of plausible robot signals; on pool frames joints shake and velocity tracking degrades."""
    shake = np.where(pool, 3.0, 0.5)[:, None]
    cmd = np.column_stack([rng.uniform(0.2, 0.6, n), rng.uniform(-0.1, 0.1, n), rng.uniform(-0.3, 0.3, n)])
    vel = cmd + rng.normal(0, 1, (n, 3)) * np.where(pool, 0.25, 0.03)[:, None]
    yaw = np.cumsum(rng.normal(0, 0.05, n))
    xy = np.cumsum(np.column_stack([np.cos(yaw), np.sin(yaw)]) * 0.05, axis=0)
    half = rng.normal(0, 0.02, (n, 2))
    quat = np.column_stack([half[:, 0], half[:, 1], np.zeros(n), np.ones(n)])
    quat /= np.linalg.norm(quat, axis=1, keepdims=True)
    return {
        F.VELOCITY: vel,
        F.POSE: np.column_stack([xy, yaw]),
        F.GOAL: xy[-1] + np.array([[0.3, 0.0]]).repeat(n, 0),
        F.ACTION: cmd,
        F.IMU_ANGULAR_VELOCITY: rng.normal(0, 0.2, (n, 3)) * shake,
        F.IMU_LINEAR_ACCELERATION: np.column_stack([rng.normal(0, 1, (n, 2)), 9.81 + rng.normal(0, 0.5, n)]),
        F.IMU_ORIENTATION: quat,
        F.JOINT_POSITION: STAND + rng.normal(0, 0.05, (n, 12)) * shake,
        F.JOINT_VELOCITY: rng.normal(0, 1.0, (n, 12)) * shake,
        F.LOCO_JOINT_TARGETS: STAND + rng.normal(0, 0.05, (n, 12)),
        F.LOCO_GAIT_PHASE: (np.arange(n) * 0.1 % 1.0)[:, None],
        F.GT_FRICTION: np.where(pool, 0.15, 0.8)[:, None],
        F.GT_ON_POOL: pool[:, None].astype(float),
        F.GT_COLLISION: np.zeros((n, 1)),
    }


def make_dataset(root: Path, episodes: int = 2, frames: int = 24, seed: int = 0, with_video: bool = True) -> Path:
    """Write a LeRobot v3.0 dataset with LeRobot's own writer; pool frames are the second half of each episode."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    rng = np.random.default_rng(seed)
    ds = LeRobotDataset.create(
        "local/synthetic", fps=FPS, features=contract_features(with_video), root=root, use_videos=with_video
    )
    for _ in range(episodes):
        pool = np.arange(frames) >= frames // 2
        cols = synthetic_frames(frames, rng, pool)
        for i in range(frames):
            frame = {k: np.asarray(v[i], np.float32).reshape(-1) for k, v in cols.items()}
            if with_video:
                frame[F.RGB] = rng.integers(0, 255, VIDEO_SHAPE, dtype=np.uint8)
            frame["task"] = "navigate"
            ds.add_frame(frame)
        ds.save_episode()
    ds.finalize()
    return root


def value_estimator(p: float = 0.2, hidden: tuple[int, ...] = (32, 16), seed: int = 0, **kw) -> EstimatorFile:
    """A 'value' estimator with random small networks on the default 47-value critic spec."""
    spec = default_critic_spec(STAND)
    return EstimatorFile(
        method="value",
        critic_input=spec,
        v_terrain=mlp_init((spec.size, *hidden, 1), "elu", p, seed=seed),
        v_flat=mlp_init((3, 16, 1), "elu", 0.0, seed=seed + 1),
        gains=kw.pop("gains", Gains(1.0, 2.0)),
        **kw,
    )
