"""The planner environments every stage builds from a profile."""

from __future__ import annotations

from collections.abc import Sequence

from travdata.eval.benchmark.profile import BenchmarkProfile
from travdata.io.planner_reward import OFFLINE_WEIGHTS, STAGE2_WEIGHTS
from travdata.sim.camera import CameraConfig
from travdata.sim.planner_env import PlannerEnvConfig

TRAIN_SCENE = "train"
TEST_SCENES = ("sparse", "dense", "unseen")
"""The paper's three test scenes."""
TRAIN_GOALS = (0, 1, 2, 3, 4)
"""Goal sequences cycled through during online training (recording uses the same list)."""


def camera(profile: BenchmarkProfile) -> CameraConfig:
    """The head camera of every stage (simulated, recorded and evaluated alike)."""
    return CameraConfig(width=profile.camera_width, height=profile.camera_height)


def env_config(
    profile: BenchmarkProfile,
    scene: str,
    *,
    depth: bool = True,
    rgb: bool = False,
    terrain: bool = True,
    episode_s: float | None = None,
) -> PlannerEnvConfig:
    """PlannerEnvConfig for `scene`: `profile.frames` frames of each used modality, the profile's bounds.

    `terrain=True` gives the paper's Stage 3-4 reward (r_goal, r_FoV, r_terrain; no collision term), the
    reward `travdata relabel rewards` gives the offline data, so both halves of an RLPD batch are scored
    alike. `terrain=False` gives the Stage-2 depth planner's (r_goal, r_FoV, r_collision; no terrain term).
    """
    weights = OFFLINE_WEIGHTS if terrain else STAGE2_WEIGHTS
    return PlannerEnvConfig(
        scene=scene,
        camera=camera(profile),
        n_depth=profile.frames,
        n_rgb=profile.frames if rgb else 0,
        max_delta=profile.max_delta,
        episode_s=profile.train_episode_s if episode_s is None else episode_s,
        weights=weights,
    )


def cycle(values: Sequence[int], n: int) -> tuple[int, ...]:
    """The first `n` entries of `values` repeated."""
    return tuple(values[i % len(values)] for i in range(n))


__all__ = ["TEST_SCENES", "TRAIN_GOALS", "TRAIN_SCENE", "camera", "cycle", "env_config"]
