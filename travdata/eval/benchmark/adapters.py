"""Glue between the benchmark's simulator envs and its stages: online T and the env's frame encoders.

`OnlineTerrainCost` evaluates the same estimator the relabel step used on the live simulator state at the
start of each planner step (r_terrain online, the cost of the frame the step leaves, as offline).
`embed_env_encoders` hands PlannerEnv its encoders with depth read as travdata.eval.planner's `FarAsMax`.
The flat observation layout itself lives in travdata.eval.planner.observation.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from travdata.eval.planner.observation import FarAsMax
from travdata.io import features as F
from travdata.label.cost_window import window_frames
from travdata.label.estimator_file import EstimatorFile
from travdata.label.estimators import make_estimator
from travdata.sim.critic_input import RobotState
from travdata.sim.planner_env import FrameEncoder
from travdata.sim.world import World


class OnlineTerrainCost:
    """TerrainCost hook: T of the live simulator state from an estimator file (value, tracking or SysID).

    Called at the start of every planner step with the command that step tracks, it builds the row a
    converted log holds for that 5 Hz frame (critic features, measured velocity, the command issued at the
    frame) and runs the estimator on the episode's recent rows (SysID needs a history window), so r_terrain
    online is the cost the relabel computes for the same frame. `inference` overrides the file's MC-dropout
    mode. With a sampled mode (naive, trunk_once, trunk_shared) the dropout masks a frame gets depend on its
    place in the batch, which differs online (a window of `history` rows) and offline (the whole dataset),
    so the two agree only up to the sampling error of n passes; closed_form, tracking and SysID (within
    `history` frames) agree to float rounding (tests/label/test_reward_agreement.py measures both). The rows kept
    grow by the file's T window (`cost_window_s`), so the window's oldest frame sees the same history as offline.
    """

    def __init__(
        self, estimator: EstimatorFile, fps: float = 5.0, history: int = 10, inference: str | None = None
    ) -> None:
        self.estimator = make_estimator(estimator, inference)
        self.fps = fps
        # the oldest frame of T's window still needs `history` rows behind it (SysID's own window)
        self.history = history + window_frames(estimator.cost_window_s, fps) - 1
        self._worlds: dict[int, tuple[Any, deque[dict[str, np.ndarray]], list[float]]] = {}
        """Per world (the training and the learning-curve env share one hook): its RobotState, the recent rows
        of its current episode and the time of its last call."""

    def __call__(self, world: World, command: np.ndarray) -> float:
        if id(world) not in self._worlds:
            self._worlds[id(world)] = (RobotState(world.model), deque(maxlen=self.history), [np.inf])
        state, rows, last_time = self._worlds[id(world)]
        if world.time_s <= last_time[0]:  # time went back (or stood still): a new episode began
            rows.clear()
        last_time[0] = world.time_s
        ctrl = world.controller
        row = state.state_features(world.data, command, ctrl.joint_targets, ctrl.gait_phase)
        row[F.VELOCITY] = world.body_velocity()[None].astype(np.float64)
        # The trunk's orientation from qpos, as the IMU reports it at this instant: MuJoCo's xquat, which
        # RobotState reads, still holds the kinematics of one physics tick earlier after mj_step.
        w, x, y, z = world.base_quat()
        row[F.IMU_ORIENTATION] = np.array([[x, y, z, w]])
        rows.append(row)
        columns = {k: np.concatenate([r[k] for r in rows]) for k in row}
        episode = np.zeros(len(rows), dtype=np.int64)
        trav = self.estimator.estimate(columns, episode, self.fps)
        return float(np.asarray(trav.cost)[-1])


def embed_env_encoders(depth: FrameEncoder | None, rgb: FrameEncoder | None) -> dict[str, FrameEncoder | None]:
    """Keyword arguments for PlannerEnv (depth wrapped by FarAsMax)."""
    return {"depth_encoder": FarAsMax(depth) if depth is not None else None, "rgb_encoder": rgb}


__all__ = ["OnlineTerrainCost", "embed_env_encoders"]
