"""Several logs, split bags, worker pools and Ray all give one merged dataset."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from convert_helpers import column, convert, frame_times_s, load, sample_log

from travdata.io import features as F
from travdata.io.sample_log import SampleLogSpec, odom_twist, write_sample_log

SPEC = SampleLogSpec(duration_s=3.0)


def test_folder_of_split_bags_is_one_log_in_time_order(tmp_path: Path) -> None:
    whole = sample_log(tmp_path, "ros1", SPEC, name="whole")
    split_dir = tmp_path / "split"
    split_dir.mkdir()
    first_half = 1_700_000_001_500_000_000
    write_sample_log(split_dir / "run_1.bag", "ros1", SPEC, edit=lambda tp, t, m: m if t >= first_half else None)
    write_sample_log(split_dir / "run_0.bag", "ros1", SPEC, edit=lambda tp, t, m: m if t < first_half else None)
    split = convert([split_dir], tmp_path / "from_split")
    single = convert([whole], tmp_path / "from_whole")
    assert split.summaries[0].frames == single.summaries[0].frames
    assert split.summaries[0].episodes == 1
    np.testing.assert_allclose(column(load(tmp_path / "from_split"), F.VELOCITY),
                               column(load(tmp_path / "from_whole"), F.VELOCITY))


@pytest.mark.parametrize("executor", ["process", pytest.param("ray", marks=pytest.mark.slow)])
def test_logs_convert_in_parallel_and_merge(tmp_path: Path, executor: str) -> None:
    if executor == "ray":
        pytest.importorskip("ray", reason="Ray is an optional extra: pip install 'travdata[ray]'")
    logs = [sample_log(tmp_path, "mcap", SPEC, name="a"),
            sample_log(tmp_path, "ros1", replace(SPEC, duration_s=2.0), name="b")]
    out = tmp_path / "merged"
    result = convert(logs, out, executor=executor, workers=2)
    dataset = load(out)
    assert dataset.meta.total_episodes == 2
    assert len(dataset) == sum(s.frames for s in result.summaries)
    np.testing.assert_allclose(column(dataset, F.VELOCITY), odom_twist(frame_times_s(out, dataset)), atol=1e-5)


def test_logs_with_different_optional_topics_are_refused(tmp_path: Path) -> None:
    from travdata.errors import TravdataError

    with_imu = sample_log(tmp_path, "mcap", SPEC, name="a")
    without_imu = sample_log(tmp_path, "mcap", SPEC, name="b", edit=lambda tp, t, m: None if tp == "/imu/data" else m)
    with pytest.raises(TravdataError, match=r"observation\.imu"):
        convert([with_imu, without_imu], tmp_path / "out")
    assert not (tmp_path / "out").exists()
