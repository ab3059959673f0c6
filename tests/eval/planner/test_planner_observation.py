"""The planner's flat observation: the simulator's dict gives the row a dataset gives; far depth is max range."""

from __future__ import annotations

import numpy as np

from travdata.eval.planner import (
    PlannerActionBounds,
    PlannerColumns,
    build_transitions,
    far_as_max,
    flatten_observation,
)


def test_online_observation_has_the_offline_layout() -> None:
    """The same state gives the same vector from the env path and from build_transitions."""
    delta = (0.2, 0.15, 0.4)
    emb = np.array([[0.5, -0.5], [0.25, 0.75]], np.float32)
    cols = PlannerColumns(
        velocity=np.array([[0.1, 0.0, 0.2], [0.3, 0.05, -0.1]]),
        pose=np.array([[0.0, 0.0, 0.0], [0.1, 0.0, np.pi / 2]]),
        goal=np.array([[2.0, 1.0], [2.0, 1.0]]),
        command=np.array([[0.0, 0.0, 0.0], [0.1, 0.15, -0.2]]),
        reward=np.zeros(2),
        done=np.zeros(2, bool),
        episode_index=np.zeros(2, int),
        frame_index=np.arange(2),
    )
    t = build_transitions(cols, PlannerActionBounds(delta), emb)
    obs_env = {
        "depth": emb[1],
        "velocity": cols.velocity[1],
        "prev_action": cols.command[1] - cols.command[0],  # the env reports the applied physical change
        "goal": np.array([1.0, -1.9]),  # goal (2, 1) from (0.1, 0) at yaw 90 degrees, in the body frame
    }
    flat = flatten_observation(obs_env, delta, use_depth=True, use_rgb=False)
    np.testing.assert_allclose(flat, t["next_obs"][0], atol=1e-6)


def test_far_depth_reads_as_maximum_range() -> None:
    d = far_as_max(np.array([[0.0, 2.0, np.nan]]))
    assert np.isinf(d[0, 0]) and d[0, 1] == 2.0 and np.isinf(d[0, 2])
