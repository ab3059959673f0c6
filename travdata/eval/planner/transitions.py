"""Offline planner transitions (o, a, r, o', a', done) from a relabelled LeRobot dataset.

The planner acts on the change of command, a_t = clamp(action_{t+1} - action_t, -b, b) / b, where `action`
is the dataset's commanded (vx, vy, yaw rate) and b the per-step bound, so planner actions lie in [-1, 1].
Its observation at frame t has the layout of travdata.eval.planner.observation: [image embeddings,
measured velocity (3), previous planner action a_{t-1} (3), goal vector in the body frame (2)].
Transitions join consecutive frames of one episode; nothing crosses an episode boundary. The builder takes
plain numpy columns so it is testable without video; `read_planner_columns` fills them from a dataset on
disk through the dataset facade (rows by episode, then frame).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from travdata.errors import FeatureSpecError
from travdata.eval.agents.buffers import FIELDS, ReplayBuffer
from travdata.eval.planner.history import episode_runs
from travdata.eval.planner.observation import PlannerActionBounds
from travdata.io import features as F
from travdata.io.dataset import LocalDataset


@dataclass(frozen=True)
class PlannerColumns:
    """The per-frame columns the planner buffer needs, N rows, any order (sorted when built)."""

    velocity: np.ndarray
    """(N, 3) measured body-frame (vx, vy, yaw rate)."""
    pose: np.ndarray
    """(N, 3) odometry (x, y, yaw)."""
    goal: np.ndarray
    """(N, 2) goal (x, y) in the odometry frame."""
    command: np.ndarray
    """(N, 3) the dataset's `action`: commanded (vx, vy, yaw rate)."""
    reward: np.ndarray
    """(N,) `next.reward`."""
    done: np.ndarray
    """(N,) `next.done`."""
    episode_index: np.ndarray
    """(N,) episode of each frame."""
    frame_index: np.ndarray
    """(N,) position of each frame within its episode."""

    def __post_init__(self) -> None:
        n = len(self.episode_index)
        shapes = {
            "velocity": (n, 3), "pose": (n, 3), "goal": (n, 2), "command": (n, 3),
            "reward": (n,), "done": (n,), "episode_index": (n,), "frame_index": (n,),
        }  # fmt: skip
        problems = [
            f"{name} has shape {np.shape(getattr(self, name))}, expected {shape}"
            for name, shape in shapes.items()
            if np.shape(getattr(self, name)) != shape
        ]
        if problems:
            raise FeatureSpecError("planner columns do not fit: " + "; ".join(problems))

    def __len__(self) -> int:
        return len(self.episode_index)


def goal_in_body_frame(pose: np.ndarray, goal: np.ndarray) -> np.ndarray:
    """The vector from robot to goal rotated into the body frame: R(-yaw) (goal - xy), shape (N, 2)."""
    d = goal - pose[:, :2]
    c, s = np.cos(pose[:, 2]), np.sin(pose[:, 2])
    return np.stack([c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]], axis=1).astype(np.float32)


def build_transitions(
    columns: PlannerColumns, bounds: PlannerActionBounds, embeddings: np.ndarray | None = None
) -> dict[str, np.ndarray]:
    """Planner transitions from frame columns; returns arrays keyed like `buffers.FIELDS`.

    For frames t = 0..n-2 of each episode of n frames: o_t, a_t, r = next.reward[t], o_{t+1}, a_{t+1},
    done = next.done[t]: LeRobot's convention, which `travdata relabel rewards` follows (the reward and end
    flag of the frame that a_t, the command change between frames t and t+1, leads to; as in the
    simulator, whose step reward and termination follow the action). The relabeller ends an episode at
    arrivals and at its last frame, so episode ends count as terminal. The previous action in o_0 is zero
    (no change before the first frame); a_{t+1} of the last transition needs action_n, which does not
    exist, and is zero (command held).
    `embeddings` (N, E) rows align with `columns` rows and are prepended to every observation.
    """
    if embeddings is not None and embeddings.shape[0] != len(columns):
        raise FeatureSpecError(f"embeddings have {embeddings.shape[0]} rows, the columns {len(columns)}")
    order = np.lexsort((columns.frame_index, columns.episode_index))
    ep = columns.episode_index[order]
    out: dict[str, list[np.ndarray]] = {k: [] for k in FIELDS}
    for run in episode_runs(ep):
        rows = order[run]
        if len(rows) < 2:
            continue
        frames = columns.frame_index[rows]
        if np.any(np.diff(frames) != 1):
            raise FeatureSpecError(
                f"episode {int(ep[run[0]])}: frame_index is not consecutive ({frames[:10].tolist()}...); "
                "the dataset is missing frames"
            )
        cmd = columns.command[rows].astype(np.float32)
        change = bounds.to_unit(np.diff(cmd, axis=0))  # change[t] = a_t for t = 0..n-2
        prev = np.concatenate([np.zeros((1, 3), np.float32), change])  # prev[t] = a_{t-1}
        parts = [
            columns.velocity[rows].astype(np.float32),
            prev,
            goal_in_body_frame(columns.pose[rows].astype(np.float64), columns.goal[rows].astype(np.float64)),
        ]
        if embeddings is not None:
            parts.insert(0, embeddings[rows].astype(np.float32))
        obs = np.concatenate(parts, axis=1)
        done = columns.done[rows].astype(bool)
        out["obs"].append(obs[:-1])
        out["action"].append(change)
        out["reward"].append(columns.reward[rows][:-1].astype(np.float32))
        out["next_obs"].append(obs[1:])
        out["next_action"].append(np.concatenate([change[1:], np.zeros((1, 3), np.float32)]))
        out["done"].append(done[:-1].astype(np.float32))
    if not out["obs"]:
        raise FeatureSpecError("no episode has two or more frames: the dataset yields no transitions")
    return {k: np.concatenate(v) for k, v in out.items()}


def offline_buffer(
    columns: PlannerColumns, bounds: PlannerActionBounds, embeddings: np.ndarray | None = None
) -> ReplayBuffer:
    """A replay buffer holding exactly the transitions of `build_transitions`."""
    t = build_transitions(columns, bounds, embeddings)
    buf = ReplayBuffer(t["obs"].shape[1], 3, len(t["obs"]))
    buf.add_many(t["obs"], t["action"], t["reward"], t["next_obs"], t["done"], t["next_action"])
    return buf


PLANNER_FEATURES = (F.VELOCITY, F.POSE, F.GOAL, F.ACTION, F.NEXT_REWARD, F.NEXT_DONE, F.EPISODE_INDEX, F.FRAME_INDEX)
"""Dataset columns `read_planner_columns` reads."""


def read_planner_columns(root: Path) -> PlannerColumns:
    """Read the planner's numeric columns from the LeRobot v3.0 dataset at `root` (no video is decoded).

    Opened through the dataset facade `LocalDataset`: checked first (a damaged dataset is one line), offline
    (never a Hugging Face Hub request), rows by episode then frame."""
    dataset = LocalDataset(root, check_videos=False)
    missing = [name for name in PLANNER_FEATURES if name not in dataset.features]
    if missing:
        raise FeatureSpecError(
            f"{root}: dataset lacks {missing} needed for the planner buffer; run `travdata relabel rewards` "
            f"to add {F.NEXT_REWARD!r}/{F.NEXT_DONE!r}, and convert with the navigation mapping for the others"
        )
    col = dataset.columns(PLANNER_FEATURES)
    return PlannerColumns(
        velocity=col[F.VELOCITY],
        pose=col[F.POSE],
        goal=col[F.GOAL],
        command=col[F.ACTION],
        reward=col[F.NEXT_REWARD].reshape(-1),
        done=col[F.NEXT_DONE].reshape(-1),
        episode_index=col[F.EPISODE_INDEX].reshape(-1),
        frame_index=col[F.FRAME_INDEX].reshape(-1),
    )


__all__ = [
    "PLANNER_FEATURES",
    "PlannerColumns",
    "build_transitions",
    "goal_in_body_frame",
    "offline_buffer",
    "read_planner_columns",
]
