"""Offline planner transitions: built from numpy columns and read back from a real LeRobot dataset."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from travdata.errors import FeatureSpecError
from travdata.eval.planner import (
    PlannerActionBounds,
    PlannerColumns,
    build_transitions,
    flatten_observation,
    goal_in_body_frame,
    offline_buffer,
    read_planner_columns,
)
from travdata.io import features as F

BOUNDS = PlannerActionBounds(max_delta=(0.1, 0.1, 0.2))


def make_columns(lengths: list[int], seed: int = 0) -> PlannerColumns:
    """Random frame columns for episodes of the given lengths; commands change by up to 2x the bound.

    next.done is set as the relabeller sets it: on each episode's last two frames (the step into the last
    frame ends the episode, and the last frame has no successor).
    """
    rng = np.random.default_rng(seed)
    n = sum(lengths)
    ep = np.concatenate([np.full(k, i) for i, k in enumerate(lengths)])
    frame = np.concatenate([np.arange(k) for k in lengths])
    command = np.concatenate([np.cumsum(rng.uniform(-0.2, 0.2, (k, 3)), axis=0) for k in lengths])
    done = np.zeros(n, bool)
    done[np.cumsum(lengths) - 1] = True
    done[np.cumsum(lengths) - 2] = True
    return PlannerColumns(
        velocity=rng.normal(size=(n, 3)).astype(np.float32),
        pose=rng.normal(size=(n, 3)).astype(np.float32),
        goal=rng.normal(size=(n, 2)).astype(np.float32),
        command=command.astype(np.float32),
        reward=rng.normal(size=n).astype(np.float32),
        done=done,
        episode_index=ep,
        frame_index=frame,
    )


def test_goal_vector_is_rotated_into_the_body_frame() -> None:
    pose = np.array([[1.0, 2.0, np.pi / 2]])  # facing +y
    goal = np.array([[1.0, 5.0]])  # 3 m straight ahead
    np.testing.assert_allclose(goal_in_body_frame(pose, goal), [[3.0, 0.0]], atol=1e-6)


@pytest.mark.parametrize("lengths", [[5], [4, 7, 3]])
def test_transition_count_and_episode_boundaries(lengths: list[int]) -> None:
    t = build_transitions(make_columns(lengths), BOUNDS)
    assert len(t["obs"]) == sum(k - 1 for k in lengths)
    # one terminal per episode: the transition into its last frame (next.done of the frame before it)
    assert t["done"].sum() == len(lengths)
    np.testing.assert_array_equal(np.flatnonzero(t["done"]), np.cumsum([k - 1 for k in lengths]) - 1)


def test_reward_and_done_of_frame_t_belong_to_transition_t() -> None:
    """LeRobot's next.reward/next.done at frame t are those of the step from t: an arrival at frame 2 of 5 is
    next.done of frame 1 and ends transition 1 (frame 1 -> 2); the last frame's values are never used."""
    cols = make_columns([5])
    done = np.array([False, True, False, True, True])
    cols = PlannerColumns(**{k: getattr(cols, k) for k in cols.__dataclass_fields__} | {"done": done})
    t = build_transitions(cols, BOUNDS)
    np.testing.assert_array_equal(t["reward"], cols.reward[:-1])
    np.testing.assert_array_equal(t["done"], [0.0, 1.0, 0.0, 1.0])


def test_action_is_clamped_change_of_command_and_reappears_as_previous_action() -> None:
    cols = make_columns([6])
    t = build_transitions(cols, BOUNDS)
    expected = np.clip(np.diff(cols.command, axis=0), [-0.1, -0.1, -0.2], [0.1, 0.1, 0.2]) / [0.1, 0.1, 0.2]
    np.testing.assert_allclose(t["action"], expected, rtol=1e-5)
    assert np.abs(t["action"]).max() <= 1.0
    # o' carries a_t as its previous action (columns 3:6); o_0's previous action is zero
    np.testing.assert_allclose(t["next_obs"][:, 3:6], t["action"])
    np.testing.assert_array_equal(t["obs"][0, 3:6], np.zeros(3))
    np.testing.assert_allclose(t["next_action"][:-1], t["action"][1:])


def test_rows_in_any_order_give_the_same_transitions() -> None:
    cols = make_columns([4, 5])
    perm = np.random.default_rng(3).permutation(len(cols))
    shuffled = PlannerColumns(**{k: getattr(cols, k)[perm] for k in cols.__dataclass_fields__})
    a, b = build_transitions(cols, BOUNDS), build_transitions(shuffled, BOUNDS)
    for key in a:
        np.testing.assert_array_equal(a[key], b[key])


def test_embeddings_are_prepended_per_frame() -> None:
    cols = make_columns([4])
    emb = np.arange(4 * 2, dtype=np.float32).reshape(4, 2)
    t = build_transitions(cols, BOUNDS, emb)
    assert t["obs"].shape == (3, 2 + 8)
    np.testing.assert_array_equal(t["obs"][:, :2], emb[:3])
    np.testing.assert_array_equal(t["next_obs"][:, :2], emb[1:])


def test_missing_frame_is_reported() -> None:
    cols = make_columns([5])
    cols = PlannerColumns(**{k: getattr(cols, k) for k in cols.__dataclass_fields__} | {
        "frame_index": np.array([0, 1, 2, 4, 5])})  # fmt: skip
    with pytest.raises(FeatureSpecError, match="not consecutive"):
        build_transitions(cols, BOUNDS)


def test_wrong_column_shape_lists_the_problem() -> None:
    cols = make_columns([3])
    with pytest.raises(FeatureSpecError, match="goal has shape"):
        fields = {k: getattr(cols, k) for k in cols.__dataclass_fields__}
        PlannerColumns(**fields | {"goal": np.zeros((3, 3))})


def write_dataset(root: Path, cols: PlannerColumns) -> None:
    """A LeRobot v3.0 dataset with the relabelled planner features (numeric only)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    vec = lambda n, names: {"dtype": "float32", "shape": (n,), "names": names}  # noqa: E731
    features = {
        F.VELOCITY: vec(3, ["vx", "vy", "wz"]),
        F.POSE: vec(3, ["x", "y", "yaw"]),
        F.GOAL: vec(2, ["x", "y"]),
        F.ACTION: vec(3, ["vx", "vy", "wz"]),
        "next.reward": {"dtype": "float32", "shape": (1,), "names": None},
        "next.done": {"dtype": "bool", "shape": (1,), "names": None},
    }
    ds = LeRobotDataset.create("travdata/test_planner", fps=5, features=features, root=root, use_videos=False)
    for ep in np.unique(cols.episode_index):
        for i in np.flatnonzero(cols.episode_index == ep):
            ds.add_frame({
                F.VELOCITY: cols.velocity[i], F.POSE: cols.pose[i], F.GOAL: cols.goal[i],
                F.ACTION: cols.command[i], "next.reward": cols.reward[i : i + 1],
                "next.done": cols.done[i : i + 1], "task": "navigate",
            })  # fmt: skip
        ds.save_episode()
    ds.finalize()


def test_buffer_from_a_lerobot_dataset_matches_the_columns(tmp_path: Path) -> None:
    cols = make_columns([6, 4])
    write_dataset(tmp_path / "ds", cols)
    read = read_planner_columns(tmp_path / "ds")
    np.testing.assert_array_equal(read.episode_index, cols.episode_index)
    np.testing.assert_allclose(read.command, cols.command)
    expected = build_transitions(cols, BOUNDS)
    buf = offline_buffer(read, BOUNDS)
    assert len(buf) == 8
    got = buf.get(np.arange(len(buf)))
    for key, value in expected.items():
        np.testing.assert_allclose(got[key], value, rtol=1e-6, err_msg=key)


def test_dataset_without_rewards_is_rejected(tmp_path: Path) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    features = {F.VELOCITY: {"dtype": "float32", "shape": (3,), "names": None}}
    root = tmp_path / "bare"
    ds = LeRobotDataset.create("travdata/bare", fps=5, features=features, root=root, use_videos=False)
    ds.add_frame({F.VELOCITY: np.zeros(3, np.float32), "task": "t"})
    ds.save_episode()
    ds.finalize()
    with pytest.raises(FeatureSpecError, match=r"next\.reward"):
        read_planner_columns(tmp_path / "bare")


def test_simulator_observation_flattens_to_the_offline_layout() -> None:
    cols = make_columns([3])
    emb = np.arange(3 * 4, dtype=np.float32).reshape(3, 4)  # [depth(3) | rgb(1)] per frame
    t = build_transitions(cols, BOUNDS, emb)
    goal_body = goal_in_body_frame(cols.pose[1:2], cols.goal[1:2])[0]
    # The env reports the change it applied before frame 1: the commanded change within the action bounds.
    bound = np.asarray(BOUNDS.max_delta)
    prev = np.clip(np.diff(cols.command[:2], axis=0)[0], -bound, bound)
    obs = {"depth": emb[1, :3], "rgb": emb[1, 3:], "velocity": cols.velocity[1], "prev_action": prev,
           "goal": goal_body}  # fmt: skip
    flat = flatten_observation(obs, BOUNDS.max_delta, use_depth=True, use_rgb=True)
    np.testing.assert_allclose(flat, t["obs"][1], rtol=1e-5)
