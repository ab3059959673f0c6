"""The planner's flat observation: one layout, built online from the simulator and offline from a dataset.

A learner sees [depth embeddings, colour embeddings, measured velocity (3), previous planner action in
[-1, 1] (3), goal in the body frame (2)]: `flatten_observation` builds it from travdata.sim's planner
observation dict (and `FlatPlannerEnv` on every step), `travdata.eval.planner.transitions.build_transitions`
from a dataset's columns, so offline and online rows mean the same thing. `FarAsMax` makes the simulator's
depth convention (no return = 0 m) match the recorded dataset's (clipped to the sensor range) before any
encoder sees a frame.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from travdata.errors import FeatureSpecError
from travdata.sim.planner_env import PlannerEnv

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
        """Clamp command changes (..., 3) to the bounds and scale them into [-1, 1].

        A dataset's command changes are clamped (a recorded log may change faster than the planner can);
        the simulator's `prev_action` is already the applied, bounded change, which `flatten_observation`
        only scales.
        """
        b = np.asarray(self.max_delta, np.float32)
        return (np.clip(delta, -b, b) / b).astype(np.float32)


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

    `obs["prev_action"]` is the applied command change in physical units, within [-max_delta, max_delta]
    (the env bounds it), so dividing by `max_delta` puts it into [-1, 1]. `depth_trunk` (an
    ImageStateEncoder) turns raw depth stacks into its flat image input (the depth planner trains its CNN);
    otherwise `obs["depth"]`/`obs["rgb"]` are already embeddings.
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


__all__ = [
    "PLANNER_STATE_DIM",
    "FarAsMax",
    "FlatPlannerEnv",
    "PlannerActionBounds",
    "far_as_max",
    "flatten_observation",
]
