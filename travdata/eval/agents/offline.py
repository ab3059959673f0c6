"""The offline buffer: planner transitions (o, a, r, o', a', done) from a relabelled LeRobot dataset.

The planner acts on the change of command, a_t = clamp(action_{t+1} - action_t, -b, b) / b, where `action`
is the dataset's commanded (vx, vy, yaw rate) and b the per-step bound, so planner actions lie in [-1, 1].
Its observation at frame t is [image embeddings, measured velocity (3), previous planner action a_{t-1} (3),
goal vector in the body frame (2)]. Transitions join consecutive frames of one episode; nothing crosses an
episode boundary. The builder takes plain numpy columns so it is testable without video;
`read_planner_columns` fills them from a dataset on disk through the dataset facade (rows by episode, then frame).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from travdata.errors import FeatureSpecError
from travdata.eval.agents.buffers import FIELDS, ReplayBuffer
from travdata.io import features as F
from travdata.io.dataset import LocalDataset
from travdata.io.features import EPISODE_INDEX, FRAME_INDEX

REWARD = F.NEXT_REWARD
"""Per-frame reward written by `travdata relabel rewards` (float)."""
DONE = F.NEXT_DONE
"""Per-frame terminal flag written by `travdata relabel rewards` (bool)."""
PLANNER_STATE_DIM = 8
"""Non-image part of the planner observation: velocity (3) + previous action (3) + body-frame goal (2)."""


@dataclass(frozen=True)
class PlannerActionBounds:
    """Per-step bound on the change of command: the planner's action space is [-max_delta, max_delta]."""

    max_delta: tuple[float, float, float] = (0.2, 0.15, 0.4)
    """Largest change per planner step of (vx m/s, vy m/s, yaw rate rad/s); travdata.sim's planner default."""

    def __post_init__(self) -> None:
        if len(self.max_delta) != 3 or min(self.max_delta) <= 0.0:
            raise FeatureSpecError(f"max_delta must be 3 positive numbers, got {self.max_delta}")

    def to_unit(self, delta: np.ndarray) -> np.ndarray:
        """Clamp command changes (..., 3) to the bounds and scale them into [-1, 1]."""
        b = np.asarray(self.max_delta, np.float32)
        return (np.clip(delta, -b, b) / b).astype(np.float32)

    def from_unit(self, action: np.ndarray) -> np.ndarray:
        """Planner actions (..., 3) in [-1, 1] -> command changes in physical units."""
        return (np.clip(action, -1.0, 1.0) * np.asarray(self.max_delta, np.float32)).astype(np.float32)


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


def _episode_runs(episode_index: np.ndarray) -> list[np.ndarray]:
    """Row positions of each episode (input already sorted by episode then frame)."""
    starts = np.flatnonzero(np.diff(episode_index, prepend=episode_index[:1] - 1))
    return np.split(np.arange(len(episode_index)), starts[1:])


def history_embeddings(
    per_frame: np.ndarray, episode_index: np.ndarray, frame_index: np.ndarray, history: int
) -> np.ndarray:
    """Stack each frame's embedding with those of the `history - 1` frames before it in its episode.

    per_frame (N, E) -> (N, history * E), oldest first, newest last; before an episode's first frame the
    first frame repeats, as travdata.sim's ObservationBuilder fills its history at reset. Rows keep the
    input order.
    """
    if history < 1:
        raise FeatureSpecError(f"history must be >= 1, got {history}")
    order = np.lexsort((frame_index, episode_index))
    out = np.empty((len(per_frame), history * per_frame.shape[1]), np.float32)
    for run in _episode_runs(episode_index[order]):
        rows = order[run]
        emb = per_frame[rows]
        for lag in range(history):
            src = np.maximum(np.arange(len(rows)) - (history - 1 - lag), 0)
            out[rows, lag * per_frame.shape[1] : (lag + 1) * per_frame.shape[1]] = emb[src]
    return out


def flatten_planner_obs(obs: Mapping[str, np.ndarray], bounds: PlannerActionBounds) -> np.ndarray:
    """travdata.sim's planner observation dict -> the flat vector the offline buffer stores.

    Layout: [depth embedding, rgb embedding (if present), velocity, previous action scaled into [-1, 1]
    by `bounds`, goal vector in the body frame], the same as `build_transitions` with embeddings given as
    [depth | rgb] per row.
    """
    parts = [np.asarray(obs["depth"], np.float32).reshape(-1)]
    if "rgb" in obs:
        parts.append(np.asarray(obs["rgb"], np.float32).reshape(-1))
    parts += [
        np.asarray(obs["velocity"], np.float32),
        bounds.to_unit(np.asarray(obs["prev_action"], np.float32)),
        np.asarray(obs["goal"], np.float32),
    ]
    return np.concatenate(parts)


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
    for run in _episode_runs(ep):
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


PLANNER_FEATURES = (F.VELOCITY, F.POSE, F.GOAL, F.ACTION, REWARD, DONE, EPISODE_INDEX, FRAME_INDEX)
"""Dataset columns `read_planner_columns` reads."""


def read_planner_columns(repo_id: str, root: Path) -> PlannerColumns:
    """Read the planner's numeric columns from the LeRobot v3.0 dataset at `root` (no video is decoded).

    Opened through the dataset facade `LocalDataset`: checked first (a damaged dataset is one line), offline
    (never a Hugging Face Hub request), rows by episode then frame. `repo_id` is kept for callers; the local
    folder is what is read."""
    del repo_id
    dataset = LocalDataset(root, check_videos=False)
    missing = [name for name in PLANNER_FEATURES if name not in dataset.features]
    if missing:
        raise FeatureSpecError(
            f"{root}: dataset lacks {missing} needed for the planner buffer; run `travdata relabel rewards` "
            f"to add {REWARD!r}/{DONE!r}, and convert with the navigation mapping for the others"
        )
    col = dataset.columns(PLANNER_FEATURES)
    return PlannerColumns(
        velocity=col[F.VELOCITY],
        pose=col[F.POSE],
        goal=col[F.GOAL],
        command=col[F.ACTION],
        reward=col[REWARD].reshape(-1),
        done=col[DONE].reshape(-1),
        episode_index=col[EPISODE_INDEX].reshape(-1),
        frame_index=col[FRAME_INDEX].reshape(-1),
    )


__all__ = [
    "DONE",
    "EPISODE_INDEX",
    "FRAME_INDEX",
    "PLANNER_FEATURES",
    "PLANNER_STATE_DIM",
    "REWARD",
    "PlannerActionBounds",
    "PlannerColumns",
    "build_transitions",
    "flatten_planner_obs",
    "goal_in_body_frame",
    "history_embeddings",
    "offline_buffer",
    "read_planner_columns",
]
