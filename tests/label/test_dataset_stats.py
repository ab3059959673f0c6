"""Every written dataset's statistics are those of its frames, in the stored unit (metres for depth).

A short sample log is converted, relabelled through the benchmark's relabel stage (which calls
`relabel_dataset`), and relabelled once more; meta/stats.json of each is compared with statistics computed
here from the frames that LeRobot's own loader returns (depth in metres).

Tolerances:
* depth: one step of the depth video's 12-bit quantisation, max_m / 4095 m (2.0 mm for the default 8.19 m).
  The converter's writer accumulates depth statistics over the frames it encodes, before quantisation; every
  decoded pixel is within half a step of the value encoded, so min, max and mean are within half a step and
  std within one. LeRobot's streaming encoder takes every frame (the non-streaming path samples
  `sample_indices(n)` frames per episode, which is every frame for episodes under 100 frames) and downsamples
  frames of 300 px or more; these frames are 64 x 48, so the statistics cover every pixel of every frame.
* numeric features: min, max, mean relative 1e-5; std absolute 1e-5. The values are float32 and LeRobot
  keeps float32, so a variance taken as E[x^2] - E[x]^2 loses about eps32 * mean^2 / std: 5e-6 for joint
  angles near 1.1 rad with a std of 0.014 rad.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from travdata.eval.benchmark.offline_data import DATASET
from travdata.eval.benchmark.offline_data import relabel as benchmark_relabel
from travdata.io import features as F
from travdata.io.convert.convert_log import ConvertOptions
from travdata.io.convert.convert_many import convert_logs
from travdata.io.convert.mapping import load_mapping
from travdata.io.convert.sample_log import SampleLogSpec, write_sample_log
from travdata.io.logs.open_log import group_logs
from travdata.label.estimator_file import load_estimator, resolve_estimator_path
from travdata.label.relabel import relabel_dataset

STATS = ("min", "max", "mean", "std")
NUMERIC = (F.VELOCITY, F.JOINT_POSITION)
ADDED = ("traversability.cost", "next.reward")
SPEC = SampleLogSpec(duration_s=4.0, gap_start_s=1.4, gap_length_s=1.4)
"""Two episodes (the gap splits the log), 64 x 48 frames, depth 1-2.1 m (inside the default 8.19 m range)."""


@pytest.fixture(scope="module")
def datasets(tmp_path_factory) -> dict[str, Path]:
    """converted -> relabelled (the benchmark's relabel stage) -> relabelled again (`relabel_dataset`)."""
    tmp = tmp_path_factory.mktemp("stats")
    log = write_sample_log(tmp / "log.mcap", "mcap", SPEC)
    convert_logs(group_logs([log]), tmp / "convert" / DATASET, load_mapping(), ConvertOptions(fps=5.0),
                 executor="inline")
    estimator = resolve_estimator_path("builtin")
    benchmark_relabel(tmp / "relabel", tmp / "convert", estimator)
    relabel_dataset(tmp / "relabel" / DATASET, tmp / "again", load_estimator(estimator))
    return {"converted": tmp / "convert" / DATASET, "relabelled": tmp / "relabel" / DATASET, "again": tmp / "again"}


def _load(root: Path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset("local/check", root=root, depth_output_unit="m")


def _stored_stats(root: Path, key: str) -> dict[str, np.ndarray]:
    stats = json.loads((root / "meta" / "stats.json").read_text())[key]
    return {name: np.asarray(stats[name], np.float64).reshape(-1) for name in (*STATS, "count")}


def _depth_frames(root: Path) -> np.ndarray:
    """(N, H, W) depth in metres, every frame, as LeRobot's loader decodes it."""
    ds = _load(root)
    return np.stack([ds[i][F.DEPTH].numpy().reshape(ds[i][F.DEPTH].shape[-2:]) for i in range(len(ds))])


def _depth_step_m(root: Path) -> float:
    info = json.loads((root / "meta" / "info.json").read_text())["features"][F.DEPTH]["info"]
    assert info["depth_unit"] == "m"
    return (info["video.depth_max"] - info["video.depth_min"]) / 4095


def _expected(values: np.ndarray) -> dict[str, np.ndarray]:
    return {"min": values.min(0), "max": values.max(0), "mean": values.mean(0), "std": values.std(0)}


def test_the_log_gives_two_episodes_of_small_frames(datasets):
    ds = _load(datasets["converted"])
    assert ds.meta.total_episodes == 2
    assert max(ds.meta.features[F.DEPTH]["shape"][:2]) < 300  # LeRobot downsamples nothing


@pytest.mark.parametrize("name", ["converted", "relabelled", "again"])
def test_depth_stats_are_those_of_the_decoded_frames_in_metres(datasets, name):
    root = datasets[name]
    depth = _depth_frames(root).astype(np.float64)
    stored = _stored_stats(root, F.DEPTH)
    step = _depth_step_m(root)
    assert stored["count"][0] == depth.size
    expected = _expected(depth.reshape(-1, 1))
    for stat in STATS:
        tol = step if stat == "std" else step / 2 + 1e-9
        np.testing.assert_allclose(stored[stat], expected[stat], rtol=0, atol=tol, err_msg=f"{name} {stat}")
    assert 1.0 < stored["max"][0] < 3.0  # metres: the sample log's depth, not millimetres or 10^6 times it


@pytest.mark.parametrize("name", ["converted", "relabelled", "again"])
@pytest.mark.parametrize("key", NUMERIC)
def test_numeric_stats_are_those_of_the_frames(datasets, name, key):
    root = datasets[name]
    ds = _load(root)
    values = np.stack([np.asarray(v, np.float64).reshape(-1) for v in ds.hf_dataset[key]])
    stored = _stored_stats(root, key)
    expected = _expected(values)
    assert stored["count"][0] == len(values)
    for stat in STATS:
        tol = {"rtol": 0, "atol": 1e-5} if stat == "std" else {"rtol": 1e-5, "atol": 1e-6}
        np.testing.assert_allclose(stored[stat], expected[stat], **tol, err_msg=f"{name} {stat}")


@pytest.mark.parametrize("name", ["relabelled", "again"])
@pytest.mark.parametrize("key", ADDED)
def test_added_features_have_stats_overall_and_per_episode(datasets, name, key):
    import pyarrow.parquet as pq

    root = datasets[name]
    ds = _load(root)
    values = np.asarray(ds.hf_dataset[key], np.float64).reshape(-1)
    episode = np.asarray(ds.hf_dataset["episode_index"])
    stored = _stored_stats(root, key)
    for stat, want in _expected(values[:, None]).items():
        np.testing.assert_allclose(stored[stat], want, rtol=1e-5, atol=1e-5, err_msg=stat)
    table = pq.read_table(sorted((root / "meta" / "episodes").glob("*/*.parquet"))[0]).to_pylist()
    assert len(table) == 2
    for row in table:
        mine = values[episode == row["episode_index"]]
        assert row[f"stats/{key}/count"] == [len(mine)]
        np.testing.assert_allclose(row[f"stats/{key}/mean"], [mine.mean()], rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(row[f"stats/{key}/max"], [mine.max()], rtol=1e-5, atol=1e-6)


def test_lerobots_episode_tools_keep_the_added_features_stats(datasets, tmp_path):
    """delete_episodes keeps a feature's stats only if meta/episodes has them for every episode."""
    from lerobot.datasets.dataset_tools import delete_episodes

    root = datasets["relabelled"]
    kept = delete_episodes(_load(root), [0], output_dir=tmp_path / "kept", repo_id="local/kept")
    values = np.asarray(kept.hf_dataset["traversability.cost"], np.float64)
    stored = _stored_stats(tmp_path / "kept", "traversability.cost")
    np.testing.assert_allclose(stored["mean"], [values.mean()], rtol=1e-5, atol=1e-6)
    depth = _stored_stats(tmp_path / "kept", F.DEPTH)
    assert 1.0 < depth["max"][0] < 3.0


def test_a_dataset_without_videos_gets_stats_for_every_feature(tmp_path):
    from label_builders import make_dataset

    from travdata.label.compose import TrackSpec
    from travdata.label.estimator_file import EstimatorFile

    src = make_dataset(tmp_path / "plain", episodes=2, frames=8, with_video=False)
    est = tmp_path / "track.safetensors"
    EstimatorFile(method="tracking", track=TrackSpec()).save(est)
    relabel_dataset(src, tmp_path / "out", load_estimator(est))
    ds = _load(tmp_path / "out")
    stats = json.loads((tmp_path / "out" / "meta" / "stats.json").read_text())
    assert set(stats) == set(ds.meta.features) - {"task"}
    done = np.asarray(ds.hf_dataset["next.done"], np.float64)
    assert stats["next.done"]["count"] == [16] and stats["next.done"]["max"] == [bool(done.max())]
    for key in ("traversability.cost", F.VELOCITY):
        values = np.stack([np.asarray(v, np.float64).reshape(-1) for v in ds.hf_dataset[key]])
        np.testing.assert_allclose(stats[key]["mean"], values.mean(0), rtol=1e-5, atol=1e-6)
