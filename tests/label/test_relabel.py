"""`relabel_dataset` writes a NEW LeRobot dataset whose labels follow their formulas from its own columns."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from label_builders import FPS, contract_features, make_dataset, value_estimator

from travdata.errors import ConfigError, FeatureSpecError
from travdata.io import features as F
from travdata.label.compose import TrackSpec
from travdata.label.estimator_file import EstimatorFile, load_estimator
from travdata.label.relabel import ADDED_FEATURES, RECORD_FILE, RelabelSettings, relabel_dataset
from travdata.label.rewards import RewardWeights


def _load(root: Path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset("local/check", root=root)


def _columns(ds) -> dict[str, np.ndarray]:
    table = ds.hf_dataset.with_format("numpy")[:]
    order = np.argsort(table["index"])
    return {k: np.asarray(v)[order] for k, v in table.items()}


@pytest.fixture(scope="module")
def relabelled(dataset_root, tmp_path_factory):
    """One relabel of the shared dataset with non-default reward weights, reused by the read-only checks."""
    est_path = tmp_path_factory.mktemp("est") / "est.safetensors"
    value_estimator().save(est_path)
    out = tmp_path_factory.mktemp("out") / "relabelled"
    weights = RewardWeights(goal=0.3, fov=0.05, terrain=0.7)
    report = relabel_dataset(dataset_root, out, load_estimator(est_path), RelabelSettings(weights=weights))
    return report, weights, est_path


def _by_hand(c: dict[str, np.ndarray], w: RewardWeights) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """The paper's reward of the step from every frame, recomputed from pose and goal by hand, and done."""
    ep, pose, goal = c["episode_index"], c[F.POSE].astype(np.float64), c[F.GOAL].astype(np.float64)
    last = np.r_[ep[1:] != ep[:-1], True]
    nxt = np.minimum(np.arange(len(ep)) + 1, len(ep) - 1)
    v = (pose[nxt, :2] - pose[:, :2]) * FPS
    mid = pose[:, 2] + 0.5 * (pose[nxt, 2] - pose[:, 2])
    into_last = ~last & last[nxt]
    switched = ~last & (np.abs(goal[nxt] - goal).max(axis=1) > 1e-6)
    done = into_last & ~switched & (np.linalg.norm(pose[nxt, :2] - goal, axis=1) <= 0.5)
    terms = {
        "goal": np.sum(v * (goal - pose[:, :2]), axis=1) + 10.0 * (switched | done),
        "fov": v[:, 0] * np.cos(mid) + v[:, 1] * np.sin(mid),
        "terrain": -c["traversability.cost"].astype(np.float64),
    }
    terms = {k: np.where(last, 0.0, t) for k, t in terms.items()}
    return terms, done | (last & done[np.maximum(np.arange(len(ep)) - 1, 0)])


def test_reward_equals_its_formula_from_the_datasets_own_columns(relabelled):
    report, w, _ = relabelled
    c = _columns(_load(report.out))
    terms, _ = _by_hand(c, w)
    for name, expected in terms.items():
        np.testing.assert_allclose(c[f"reward.{name}"], expected, rtol=1e-5, atol=1e-5)
    expected = w.goal * terms["goal"] + w.fov * terms["fov"] + w.terrain * terms["terrain"]
    np.testing.assert_allclose(c["next.reward"], expected, rtol=1e-5, atol=1e-5)
    assert (terms["goal"] > 5).sum() == 2, "each synthetic episode ends at its goal: one arrival bonus each"


def test_cost_is_composed_from_the_written_parts_and_w1_is_in_unit_interval(relabelled):
    c = _columns(_load(relabelled[0].out))
    w1 = c["traversability.weight"]
    assert np.all((w1 >= 0) & (w1 <= 1))
    assert len(np.unique(w1)) > 1, "the synthetic estimator's sigma should move w1 off a constant"
    np.testing.assert_allclose(w1, np.clip(1.0 - 2.0 * c["traversability.sigma"], 0, 1), rtol=1e-5, atol=1e-6)
    t = w1 * c["traversability.value"] + (1 - w1) * c["traversability.track"]
    np.testing.assert_allclose(c["traversability.cost"], t, rtol=1e-5, atol=1e-5)
    track = np.linalg.norm(c[F.ACTION][:, :2] - c[F.VELOCITY][:, :2], axis=1)
    np.testing.assert_allclose(c["traversability.track"], track, rtol=1e-5, atol=1e-6)


def test_next_reward_and_done_follow_lerobots_convention(relabelled):
    """next.* at frame t describe the step from t to t+1: it ends the episode when it reaches the last goal.

    The fixture's synthetic episodes each end at their goal, so none is truncated."""
    c = _columns(_load(relabelled[0].out))
    ep = c["episode_index"]
    last = np.r_[ep[1:] != ep[:-1], True]
    _, done = _by_hand(c, relabelled[1])
    np.testing.assert_array_equal(c["next.done"].astype(bool), done)
    assert c["next.done"][last].all() and (c["next.reward"][last] == 0).all()  # the last frame starts no step
    into_last = np.flatnonzero(last) - 1
    assert c["next.done"][into_last].all() and c["next.done"][~last].sum() == len(into_last)
    assert not c["next.truncated"].any()


def test_collision_weight_is_refused_offline():
    with pytest.raises(ConfigError, match="no collision detector"):
        RelabelSettings(weights=RewardWeights(collision=1.0))


@pytest.mark.parametrize(
    ("goals", "end_m", "arrived", "done"),
    [
        ([(5, 0), (5, 0), (9, 0), (9, 0)], 0.2, [False, True, True, False], [False, False, True, False]),
        ([(5, 0), (5, 0), (5, 0), (5, 0)], 0.2, [False, False, True, False], [False, False, True, False]),
        ([(5, 0), (5, 0), (5, 0), (5, 0)], 0.8, [False, False, False, False], [False, False, False, False]),
        ([(5, 0), (5, 0), (5, 0), (9, 0)], 0.2, [False, False, True, False], [False, False, False, False]),
    ],
    ids=["switch-then-last-goal", "last-goal-only", "ends-short-of-goal", "mid-run-switch-on-last-step"],
)
def test_arrivals_are_read_from_goal_switches_and_the_runs_last_goal(goals, end_m, arrived, done):
    from travdata.label.rewards import dataset_arrivals

    goal = np.asarray(goals, float)
    pose = np.zeros((4, 3))
    pose[-1, 0] = goal[-2, 0] - end_m  # the end frame lies end_m short of the goal of the step into it
    got_arrived, got_done = dataset_arrivals(pose, goal, np.zeros(4, int), 0.5)
    np.testing.assert_array_equal(got_arrived, arrived)
    np.testing.assert_array_equal(got_done, done)


def test_videos_are_copied_byte_for_byte_and_frames_decode(relabelled, dataset_root):
    out = relabelled[0].out
    src_videos = sorted((dataset_root / "videos").rglob("*.mp4"))
    assert src_videos
    for src in src_videos:
        assert (out / src.relative_to(dataset_root)).read_bytes() == src.read_bytes()
    frame = _load(out)[5]
    assert tuple(frame[F.RGB].shape) == (3, 48, 64)
    assert "traversability.cost" in frame


def test_stats_and_record_are_updated(relabelled):
    report, w, est_path = relabelled
    ds = _load(report.out)
    for name in ADDED_FEATURES:
        assert name in ds.meta.features
        if name != "next.done":
            col = _columns(ds)[name]
            np.testing.assert_allclose(ds.meta.stats[name]["mean"], [col.mean()], rtol=1e-4, atol=1e-5)
    record = json.loads((report.out / RECORD_FILE).read_text())
    assert record["estimator"]["sha256"] == load_estimator(est_path).sha256
    assert record["estimator"]["settings"] == {
        "method": "value",
        "inference": "trunk_once",
        "passes": 20,
        "seed": 0,
        "cost_window_s": 0.0,
    }
    assert record["reward_weights"]["terrain"] == w.terrain


def test_input_dataset_is_left_untouched(relabelled, dataset_root):
    ds = _load(dataset_root)
    assert not set(ADDED_FEATURES) & set(ds.meta.features)


def test_relabelling_again_replaces_old_labels(relabelled, tmp_path):
    report, _, est_path = relabelled
    out = tmp_path / "again"
    relabel_dataset(report.out, out, load_estimator(est_path), RelabelSettings(weights=RewardWeights(terrain=0.0)))
    c = _columns(_load(out))
    per_step = 0.2 * c["reward.goal"] + 0.02 * c["reward.fov"]
    np.testing.assert_allclose(c["next.reward"], per_step, rtol=1e-5, atol=1e-5)


def test_missing_critic_features_fail_and_leave_no_output(tmp_path):
    feats = contract_features(with_video=False)
    root = tmp_path / "no_joints"
    make_dataset(root, episodes=1, frames=8, with_video=False)
    # drop joint states with LeRobot's own tool so the critic cannot be fed
    from lerobot.datasets.dataset_tools import remove_feature
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    src = tmp_path / "lacking"
    remove_feature(LeRobotDataset("local/x", root=root), [F.JOINT_POSITION, F.JOINT_VELOCITY], output_dir=src)
    assert F.JOINT_POSITION in feats
    est = tmp_path / "est.safetensors"
    value_estimator().save(est)
    out = tmp_path / "out"
    with pytest.raises(FeatureSpecError, match=r"missing feature 'observation.joints.position'.*\n.*joints.velocity"):
        relabel_dataset(src, out, load_estimator(est))
    assert not out.exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".out")] == []


def _fail_in(monkeypatch, where: str) -> None:
    """Make one step of the write fail: LeRobot's copy, or travdata's statistics (a full disk, simulated)."""
    import lerobot.datasets.dataset_tools as tools
    import pyarrow.parquet as pq

    def boom(*args, **kwargs):
        raise OSError(28, "No space left on device (simulated)")

    monkeypatch.setattr(*{"copy": (tools, "modify_features"), "stats": (pq, "write_table")}[where], boom)


@pytest.mark.parametrize("where", ["copy", "stats"])
def test_failure_while_writing_leaves_no_output_no_staging_and_no_created_parent(
    tmp_path, monkeypatch, dataset_root, where
):
    est = tmp_path / "est.safetensors"
    value_estimator().save(est)
    loaded = load_estimator(est)
    out = tmp_path / "new" / "deeper" / "out"
    _fail_in(monkeypatch, where)
    with pytest.raises(OSError, match="No space left"):
        relabel_dataset(dataset_root, out, loaded)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["est.safetensors"]


def test_overwrite_replaces_an_existing_dataset_only_once_the_new_one_is_complete(
    relabelled, tmp_path, monkeypatch, dataset_root
):
    report, _, est_path = relabelled
    out = tmp_path / "out"
    shutil.copytree(report.out, out)
    before = {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()}
    _fail_in(monkeypatch, "stats")
    with pytest.raises(OSError):
        relabel_dataset(dataset_root, out, load_estimator(est_path), overwrite=True)
    assert {p.relative_to(out): p.read_bytes() for p in out.rglob("*") if p.is_file()} == before
    monkeypatch.undo()
    weights = RewardWeights(terrain=0.0)
    relabel_dataset(dataset_root, out, load_estimator(est_path), RelabelSettings(weights=weights), overwrite=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]
    record = json.loads((out / RECORD_FILE).read_text())
    assert record["reward_weights"]["terrain"] == 0.0


@pytest.mark.parametrize(
    ("where", "message"),
    [
        ("same", "is the input"),
        ("inside", "is inside the input"),
        ("around", "contains the input"),
        ("exists", "already exists"),
    ],
)
def test_output_must_be_new_and_apart_from_the_input(dataset_root, estimator_path, tmp_path, where, message):
    out = {
        "same": dataset_root,
        "inside": dataset_root / "sub",
        "around": dataset_root.parent,
        "exists": tmp_path / "notes",
    }[where]
    (tmp_path / "notes").mkdir()
    before = sorted(dataset_root.rglob("*"))
    with pytest.raises(ConfigError, match=message):
        relabel_dataset(dataset_root, out, load_estimator(estimator_path), overwrite=where != "exists")
    assert sorted(dataset_root.rglob("*")) == before


def test_overwrite_refuses_a_folder_that_is_not_a_dataset(dataset_root, estimator_path, tmp_path):
    out = tmp_path / "notes"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    with pytest.raises(ConfigError, match="not a dataset"):
        relabel_dataset(dataset_root, out, load_estimator(estimator_path), overwrite=True)
    assert (out / "keep.txt").read_text() == "mine"


def test_tracking_baseline_writes_tracking_error_as_cost(dataset_root, tmp_path):
    est = tmp_path / "track.safetensors"
    EstimatorFile(method="tracking", track=TrackSpec()).save(est)
    out = tmp_path / "out"
    relabel_dataset(dataset_root, out, load_estimator(est))
    c = _columns(_load(out))
    np.testing.assert_allclose(c["traversability.cost"], c["traversability.track"])
    assert np.all(c["traversability.weight"] == 0)


def test_a_killed_relabels_staging_is_removed_by_the_next_one_and_a_running_ones_kept(
    dataset_root, estimator_path, tmp_path
):
    import os
    import subprocess
    import sys

    dead = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    stale = tmp_path / f".out.partial-{int(dead.stdout)}-deadbeef"
    running = tmp_path / f".out.partial-{os.getpid()}-cafecafe"
    for folder in (stale, running):
        (folder / "data").mkdir(parents=True)
    relabel_dataset(dataset_root, tmp_path / "out", load_estimator(estimator_path))
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([running.name, "out", estimator_path.name])


def test_overwrite_never_replaces_a_dataset_that_holds_the_estimator_file(relabelled, tmp_path, dataset_root):
    report, _, est_path = relabelled
    out = tmp_path / "old"
    shutil.copytree(report.out, out)
    shutil.copyfile(est_path, out / "est.safetensors")
    with pytest.raises(ConfigError, match="contains the input"):
        relabel_dataset(dataset_root, out, load_estimator(out / "est.safetensors"), overwrite=True)
    assert (out / "est.safetensors").read_bytes() == est_path.read_bytes()


@pytest.mark.parametrize(
    ("end_m", "episode", "done", "truncated"),
    [
        # reaches its last goal: the step into the last frame terminates, the last frame repeats it
        (0.2, [0, 0, 0, 0], [0, 0, 1, 1], [0, 0, 0, 0]),
        # the log ends short of the goal: the episode is cut (truncated), never done
        (0.8, [0, 0, 0, 0], [0, 0, 0, 0], [0, 0, 1, 1]),
        # a one-frame episode starts no step: truncated; the three-frame one before it is cut too
        (0.8, [0, 0, 0, 1], [0, 0, 0, 0], [0, 1, 1, 1]),
    ],
    ids=["terminated", "truncated", "one-frame-episode"],
)
def test_done_is_termination_and_truncated_is_the_end_of_a_log(end_m, episode, done, truncated):
    from travdata.label.rewards import planner_rewards

    goal = np.tile([5.0, 0.0], (4, 1))
    pose = np.zeros((4, 3))
    pose[:, 0] = np.linspace(0.0, 5.0 - end_m, 4)
    out = planner_rewards({F.POSE: pose, F.GOAL: goal}, np.asarray(episode), np.zeros(4), RewardWeights(), FPS)
    np.testing.assert_array_equal(out["next.done"], np.asarray(done, bool))
    np.testing.assert_array_equal(out["next.truncated"], np.asarray(truncated, bool))
    last = np.r_[np.diff(episode) != 0, True]
    assert not (out["next.done"] & out["next.truncated"]).any()
    assert (out["next.done"] | out["next.truncated"])[last].all()  # every episode ends one way or the other
