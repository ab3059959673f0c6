"""`relabel_dataset` writes a NEW LeRobot dataset whose labels follow their formulas from its own columns."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from label_builders import contract_features, make_dataset, value_estimator

from travdata.errors import FeatureSpecError, TravdataError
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


def test_reward_equals_its_formula_from_the_datasets_own_columns(relabelled):
    report, w, _ = relabelled
    c = _columns(_load(report.out))
    vel, pose, goal = c[F.VELOCITY], c[F.POSE], c[F.GOAL]
    yaw = pose[:, 2]
    v_world = np.column_stack(
        [np.cos(yaw) * vel[:, 0] - np.sin(yaw) * vel[:, 1], np.sin(yaw) * vel[:, 0] + np.cos(yaw) * vel[:, 1]]
    )
    dist = np.linalg.norm(goal - pose[:, :2], axis=1)
    r_goal = np.sum(v_world * (goal - pose[:, :2]), axis=1) + 10.0 * (dist < 0.5)
    r_terrain = -c["traversability.cost"]
    expected = w.goal * r_goal + w.fov * vel[:, 0] + w.terrain * r_terrain
    np.testing.assert_allclose(c["reward.goal"], r_goal, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(c["reward.fov"], vel[:, 0], rtol=1e-6)
    np.testing.assert_allclose(c["reward.terrain"], r_terrain, rtol=1e-6)
    np.testing.assert_allclose(c["next.reward"], expected[_successor(c["episode_index"])], rtol=1e-5, atol=1e-5)
    assert (dist < 0.5).any(), "the synthetic goals must produce some arrivals for the check to mean something"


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


def _successor(episode: np.ndarray) -> np.ndarray:
    """Row of the next frame in the same episode (an episode's last frame stands for itself)."""
    last = np.r_[episode[1:] != episode[:-1], True]
    return np.arange(len(episode)) + 1 - last


def test_next_reward_and_done_follow_lerobots_convention(relabelled):
    """next.* at frame t describe the step from t to t+1: arrivals and episode ends of frame t+1."""
    c = _columns(_load(relabelled[0].out))
    ep = c["episode_index"]
    last = np.r_[ep[1:] != ep[:-1], True]
    arrived = np.linalg.norm(c[F.GOAL] - c[F.POSE][:, :2], axis=1) < 0.5
    done = c["next.done"].astype(bool)
    np.testing.assert_array_equal(done, (last | arrived)[_successor(ep)])
    assert done[last].all()
    frames = np.flatnonzero(arrived & ~last)
    assert frames.size and frames.min() > 0, "the synthetic goals must produce arrivals inside an episode"
    assert done[frames - 1].all()  # the step into an arrival frame ends the episode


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
    per_frame = 0.2 * c["reward.goal"] + 0.02 * c["reward.fov"]
    np.testing.assert_allclose(c["next.reward"], per_frame[_successor(c["episode_index"])], rtol=1e-5, atol=1e-5)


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


def test_failure_while_writing_removes_the_temporary_folder(tmp_path, monkeypatch, dataset_root):
    import lerobot.datasets.dataset_tools as tools

    def boom(*args, **kwargs):
        raise ValueError("disk full (simulated)")

    monkeypatch.setattr(tools, "recompute_stats", boom)
    est = tmp_path / "est.safetensors"
    value_estimator().save(est)
    out = tmp_path / "out"
    with pytest.raises(TravdataError, match="disk full"):
        relabel_dataset(dataset_root, out, load_estimator(est))
    assert list(tmp_path.iterdir()) == [est]


@pytest.mark.parametrize("where", ["same", "inside", "exists"])
def test_output_must_be_new_and_outside_the_input(dataset_root, estimator_path, tmp_path, where):
    out = {"same": dataset_root, "inside": dataset_root / "sub", "exists": tmp_path}[where]
    with pytest.raises(TravdataError, match=r"already exists|must not be the input"):
        relabel_dataset(dataset_root, out, load_estimator(estimator_path))


def test_tracking_baseline_writes_tracking_error_as_cost(dataset_root, tmp_path):
    est = tmp_path / "track.safetensors"
    EstimatorFile(method="tracking", track=TrackSpec()).save(est)
    out = tmp_path / "out"
    relabel_dataset(dataset_root, out, load_estimator(est))
    c = _columns(_load(out))
    np.testing.assert_allclose(c["traversability.cost"], c["traversability.track"])
    assert np.all(c["traversability.weight"] == 0)
