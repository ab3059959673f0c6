"""A converted dataset edited with LeRobot's own dataset_tools keeps every feature's statistics.

LeRobot's delete / split / merge rebuild stats.json from the per-episode stats in meta/episodes, so a feature
keeps its statistics only if the writer stored them for every episode. The dataset is three episodes from two
sample logs (one with a gap), with either depth format; after each tool, stats.json must hold every feature
travdata wrote, with values equal to statistics recomputed from the frames left. meta/travdata.json is not
copied by those tools (LeRobot rebuilds meta/ from its own files), so reading provenance afterwards fails
with a line saying so; observation.state's layout survives in the feature's info.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from convert_helpers import sample_log

from travdata.errors import TravdataError
from travdata.io import features as F
from travdata.io.convert.convert_log import ConvertOptions
from travdata.io.convert.convert_many import convert_logs, read_provenance
from travdata.io.convert.dataset_features import STATE_LAYOUT_INFO, DepthStorage
from travdata.io.convert.mapping import load_mapping
from travdata.io.convert.sample_log import SampleLogSpec
from travdata.io.logs.open_log import group_logs

SPEC = SampleLogSpec(duration_s=2.6, width=32, height=16)
GAPPED = replace(SPEC, gap_start_s=1.0, gap_length_s=1.2)
"""Log 'a' splits at its gap into two episodes, log 'b' is one: three episodes in all."""
STATS = ("min", "max", "mean", "std")
pytestmark = pytest.mark.slow  # two conversions and six dataset_tools runs: about a minute on a 2-core VM
NUMERIC = (F.STATE, F.VELOCITY, F.POSE, F.ACTION, F.GOAL, F.IMU_ANGULAR_VELOCITY, F.IMU_LINEAR_ACCELERATION,
           F.IMU_ORIENTATION, F.JOINT_POSITION, F.JOINT_VELOCITY, F.LOCO_JOINT_TARGETS, F.LOCO_GAIT_PHASE,
           F.GT_FRICTION, F.GT_ON_POOL, F.GT_COLLISION)


@pytest.fixture(scope="module", params=["video", "float32"])
def converted(request, tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp(f"tools_{request.param}")
    logs = [sample_log(tmp, "mcap", GAPPED, name="a"), sample_log(tmp, "mcap", SPEC, name="b")]
    out = tmp / "ds"
    convert_logs(group_logs(logs), out, load_mapping(), ConvertOptions(fps=5.0, depth=DepthStorage(request.param)),
                 executor="inline")
    return out


def _load(root: Path):
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset(f"local/{root.name}", root=root, depth_output_unit="m")


def _written_features(root: Path) -> list[str]:
    """Every feature the conversion declared (LeRobot's own index columns left out)."""
    features = json.loads((root / "meta" / "info.json").read_text())["features"]
    return [k for k in features if k not in ("timestamp", "frame_index", "episode_index", "index", "task_index")]


def _stats(root: Path) -> dict:
    return json.loads((root / "meta" / "stats.json").read_text())


@pytest.fixture(scope="module")
def edited(converted, tmp_path_factory) -> dict[str, Path]:
    """The converted dataset after each of LeRobot's dataset_tools: tool -> root of the result.

    delete: episode 1 (the gapped log's second) removed; split: the 'train' part (episodes 0 and 2); merge:
    the 'val' and 'train' parts merged back, in that order.
    """
    from lerobot.datasets.dataset_tools import delete_episodes, merge_datasets, split_dataset

    tmp = tmp_path_factory.mktemp("edited")
    source = _load(converted)
    delete_episodes(source, [1], output_dir=tmp / "deleted", repo_id="local/deleted")
    parts = split_dataset(source, {"train": [0, 2], "val": [1]}, output_dir=tmp / "split")
    merge_datasets([parts["val"], parts["train"]], "local/merged", output_dir=tmp / "merged")
    return {"delete": tmp / "deleted", "split": tmp / "split" / "train", "merge": tmp / "merged"}


def test_the_conversion_gives_three_episodes_with_stats_per_episode(converted) -> None:
    import pyarrow.parquet as pq

    assert _load(converted).meta.total_episodes == 3
    rows = [row for path in sorted((converted / "meta" / "episodes").rglob("*.parquet"))
            for row in pq.read_table(path).to_pylist()]
    assert len(rows) == 3
    for key in _written_features(converted):
        for row in rows:
            assert row.get(f"stats/{key}/mean") is not None, f"episode {row['episode_index']} has no {key} stats"


@pytest.mark.parametrize("tool", ["delete", "split", "merge"])
def test_every_feature_keeps_its_stats(converted, edited, tool) -> None:
    root = edited[tool]
    stats = _stats(root)
    missing = [k for k in _written_features(converted) if k not in stats]
    assert not missing, f"{tool} lost the stats of {missing}"
    assert _written_features(root) == _written_features(converted)


@pytest.mark.parametrize("tool", ["delete", "split", "merge"])
@pytest.mark.parametrize("key", NUMERIC)
def test_numeric_stats_equal_those_of_the_frames_left(converted, edited, tool, key) -> None:
    root = edited[tool]
    ds = _load(root)
    values = np.stack([np.asarray(v, np.float64).reshape(-1) for v in ds.hf_dataset[key]])
    stored = {name: np.asarray(v, np.float64).reshape(-1) for name, v in _stats(root)[key].items()}
    assert stored["count"][0] == len(values) == len(ds)
    expected = {"min": values.min(0), "max": values.max(0), "mean": values.mean(0), "std": values.std(0)}
    for stat in ("min", "max", "mean"):
        np.testing.assert_allclose(stored[stat], expected[stat], rtol=1e-5, atol=2e-6, err_msg=f"{tool} {stat}")
    # LeRobot pools per-episode float32 statistics (variance as E[x^2] - mean^2), so a std carries an error of
    # about sqrt(float32 eps) times the mean: 4e-4 (1 + |mean|) bounds it.
    bound = 4e-4 * (1 + np.abs(expected["mean"]))
    assert np.all(np.abs(stored["std"] - expected["std"]) <= bound), f"{tool} std {stored['std']} {expected['std']}"


@pytest.mark.parametrize("tool", ["delete", "merge"])
def test_depth_stats_equal_those_of_the_frames_left(converted, edited, tool) -> None:
    root = edited[tool]
    ds = _load(root)
    depth = np.concatenate([ds[i][F.DEPTH].numpy().reshape(-1) for i in range(len(ds))]).astype(np.float64)
    stored = {name: np.asarray(v, np.float64).reshape(-1) for name, v in _stats(root)[F.DEPTH].items()}
    info = json.loads((root / "meta" / "info.json").read_text())["features"][F.DEPTH]
    step = (info["info"]["video.depth_max"] - info["info"]["video.depth_min"]) / 4095 if info["dtype"] == "video" \
        else 1e-6  # float32 depth images are exact
    for stat, want in {"min": depth.min(), "max": depth.max(), "mean": depth.mean(), "std": depth.std()}.items():
        np.testing.assert_allclose(stored[stat], [want], rtol=0, atol=step, err_msg=f"{tool} {stat}")
    assert 0.9 < stored["max"][0] < 3.0  # metres


@pytest.mark.parametrize("tool", ["delete", "split", "merge"])
def test_state_layout_survives_and_provenance_is_reported_missing(converted, edited, tool) -> None:
    root = edited[tool]
    before = json.loads((converted / "meta" / "info.json").read_text())["features"][F.STATE]
    after = json.loads((root / "meta" / "info.json").read_text())["features"][F.STATE]
    assert after["names"] == before["names"]
    assert after["info"][STATE_LAYOUT_INFO] == before["info"][STATE_LAYOUT_INFO]
    assert read_provenance(converted)["logs"]  # the conversion itself has it
    with pytest.raises(TravdataError, match=r"meta/travdata\.json.*LeRobot's dataset tools"):
        read_provenance(root)
