"""Glue between the simulator's planner env and the learners: flat observations, depth range, online T.

The learners see flat vectors laid out exactly as `travdata.eval.agents.offline.build_transitions` builds
them from a dataset: [depth embeddings, colour embeddings, measured velocity (3), previous planner action
in [-1, 1] (3), goal in the body frame (2)]. `FlatPlannerEnv` produces that layout online, so offline and
online rows mean the same thing. `FarAsMax` makes the simulator's depth convention (no return = 0 m) match
the recorded dataset's (clipped to the sensor range) before any encoder sees a frame. `OnlineTerrainCost`
evaluates the same estimator the relabel step used on the live simulator state at the start of each planner
step (r_terrain online, the cost of the frame the step leaves, as offline).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from travdata.io import features as F
from travdata.label.estimator_file import EstimatorFile
from travdata.label.estimators import make_estimator
from travdata.sim.planner_env import FrameEncoder, PlannerEnv
from travdata.sim.world import World


def far_as_max(depth_m: np.ndarray) -> np.ndarray:
    """Depth with invalid pixels (<= 0, NaN) as +inf, which the encoders read as maximum range."""
    d = np.asarray(depth_m, dtype=np.float32)
    return np.where(np.isfinite(d) & (d > 0.0), d, np.inf).astype(np.float32)


class FarAsMax:
    """A FrameEncoder that applies `far_as_max` to depth frames before the wrapped encoder."""

    def __init__(self, inner: Any) -> None:
        self.inner = inner

    def output_shape(self, input_shape: tuple[int, ...]) -> tuple[int, ...]:
        return tuple(self.inner.output_shape(input_shape))

    def __call__(self, frames: np.ndarray) -> np.ndarray:
        return np.asarray(self.inner(far_as_max(frames)), np.float32)

    def embed(self, frames: np.ndarray) -> np.ndarray:
        """Per-frame embeddings (N, E) of N depth frames."""
        return np.asarray(self.inner.embed(far_as_max(frames)), np.float32)


def flatten_observation(
    obs: dict[str, np.ndarray],
    max_delta: Sequence[float],
    use_depth: bool,
    use_rgb: bool,
    depth_trunk: Any | None = None,
) -> np.ndarray:
    """One flat planner observation (see the module docstring) from a PlannerEnv observation dict.

    `depth_trunk` (an ImageStateEncoder) turns raw depth stacks into its flat image input (the depth
    planner trains its CNN); otherwise `obs["depth"]`/`obs["rgb"]` are already embeddings.
    """
    state = np.concatenate(
        [
            np.asarray(obs["velocity"], np.float32),
            np.asarray(obs["prev_action"], np.float32) / np.asarray(max_delta, np.float32),
            np.asarray(obs["goal"], np.float32),
        ]
    )
    if depth_trunk is not None:
        return depth_trunk.flatten(far_as_max(obs["depth"]), state)
    parts = []
    if use_depth:
        parts.append(np.asarray(obs["depth"], np.float32).reshape(-1))
    if use_rgb:
        parts.append(np.asarray(obs["rgb"], np.float32).reshape(-1))
    return np.concatenate([*parts, state]).astype(np.float32)


class FlatPlannerEnv(gym.Wrapper):
    """PlannerEnv with flat observations; every reset moves to the next goal sequence of the scene.

    `on_step()` is called after every step (progress bars). The action space stays the env's Box
    [-max_delta, max_delta]; the learners' [-1, 1] actions map onto it affinely
    (travdata.eval.agents.loop.to_env_action), i.e. command change = action * max_delta.
    """

    def __init__(
        self,
        env: PlannerEnv,
        use_depth: bool = True,
        use_rgb: bool = False,
        depth_trunk: Any = None,
        goal_indices: Sequence[int] = (0,),
        on_step: Callable[[], None] | None = None,
    ) -> None:
        super().__init__(env)
        self.on_step = on_step
        self.use_depth, self.use_rgb, self.depth_trunk = use_depth, use_rgb, depth_trunk
        self.goal_indices = tuple(goal_indices)
        self._resets = 0
        self.max_delta = tuple(env.config.max_delta)
        probe = {k: np.zeros(s.shape, np.float32) for k, s in env.observation_space.spaces.items()}
        dim = len(self._flat(probe))
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (dim,), np.float32)

    @property
    def reset_count(self) -> int:
        """Goal-cycling resets so far (checkpointed so a resumed run continues the cycle)."""
        return self._resets

    def set_reset_count(self, n: int) -> None:
        """Continue the goal cycle as if `n` resets had happened."""
        self._resets = int(n)

    def _flat(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        return flatten_observation(obs, self.max_delta, self.use_depth, self.use_rgb, self.depth_trunk)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        """Reset on the next goal sequence; ``options={"keep_goals": True}`` keeps the scene's goals as set."""
        options = dict(options or {})
        if options.pop("keep_goals", False):
            obs, info = self.env.reset(seed=seed, options=options or None)
        else:
            goal = self.goal_indices[self._resets % len(self.goal_indices)]
            self._resets += 1
            obs, info = self.env.reset(seed=seed, options={"goal_index": goal, **options})
        return self._flat(obs), info

    def step(self, action):
        obs, reward, term, trunc, info = self.env.step(action)
        if self.on_step is not None:
            self.on_step()
        return self._flat(obs), reward, term, trunc, info


class OnlineTerrainCost:
    """TerrainCost hook: T of the live simulator state from an estimator file (value, tracking or SysID).

    Called at the start of every planner step with the command that step tracks, it builds the row a
    converted log holds for that 5 Hz frame (critic features, measured velocity, the command issued at the
    frame) and runs the estimator on the episode's recent rows (SysID needs a history window), so r_terrain
    online is the cost the relabel computes for the same frame. `inference` overrides the file's MC-dropout
    mode. With a sampled mode (naive, trunk_once, trunk_shared) the dropout masks a frame gets depend on its
    place in the batch, which differs online (a window of `history` rows) and offline (the whole dataset),
    so the two agree only up to the sampling error of n passes; closed_form, tracking and SysID (within
    `history` frames) agree to float rounding (tests/label/test_reward_agreement.py measures both).
    """

    def __init__(
        self, estimator: EstimatorFile, fps: float = 5.0, history: int = 10, inference: str | None = None
    ) -> None:
        from travdata.sim.critic_input import RobotState

        self.estimator = make_estimator(estimator, inference)
        self.fps = fps
        self.history = history
        self._state_cls = RobotState
        self._worlds: dict[int, tuple[Any, deque[dict[str, np.ndarray]], list[float]]] = {}
        """Per world (the training and the learning-curve env share one hook): its RobotState, the recent rows
        of its current episode and the time of its last call."""

    def __call__(self, world: World, command: np.ndarray) -> float:
        if id(world) not in self._worlds:
            self._worlds[id(world)] = (self._state_cls(world.model), deque(maxlen=self.history), [np.inf])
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


__all__ = [
    "FarAsMax",
    "FlatPlannerEnv",
    "OnlineTerrainCost",
    "embed_env_encoders",
    "far_as_max",
    "flatten_observation",
]
