"""Several logs, split bags, worker pools and Ray all give one merged dataset."""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from convert_helpers import column, convert, frame_times_s, load, sample_log

from travdata.errors import ConfigError, CorruptLogError
from travdata.io import features as F
from travdata.io.convert import convert_many
from travdata.io.convert.sample_log import SampleLogSpec, odom_twist, write_sample_log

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
    updates: list[convert_many.LogProgress] = []
    result = convert(logs, out, executor=executor, workers=2, progress=updates.append)
    dataset = load(out)
    assert dataset.meta.total_episodes == 2
    assert len(dataset) == sum(s.frames for s in result.summaries)
    np.testing.assert_allclose(column(dataset, F.VELOCITY), odom_twist(frame_times_s(out, dataset)), atol=1e-5)
    for index in range(len(logs)):  # each log's reports crossed the process boundary whole, in order
        own = [u for u in updates if u.log_index == index]
        assert own[0].kind == "total" and own[-1].kind == "done"
        assert 0 < sum(u.count for u in own if u.kind == "advance") <= own[0].count  # counts what it read


def test_logs_with_different_optional_topics_are_refused(tmp_path: Path) -> None:
    from travdata.errors import TravdataError

    with_imu = sample_log(tmp_path, "mcap", SPEC, name="a")
    without_imu = sample_log(tmp_path, "mcap", SPEC, name="b", edit=lambda tp, t, m: None if tp == "/imu/data" else m)
    with pytest.raises(TravdataError, match=r"observation\.imu"):
        convert([with_imu, without_imu], tmp_path / "out")
    assert not (tmp_path / "out").exists()


def _fail_if_called(*args, **kwargs):
    raise AssertionError("a log was converted although the options are invalid")


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"workers": 0}, "--workers must be"),
        ({"workers": -2}, "--workers must be"),
        ({"executor": "nonsense"}, "unknown executor 'nonsense'"),
    ],
)
def test_bad_worker_options_are_refused_before_any_work(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                        kwargs: dict, message: str) -> None:
    log = sample_log(tmp_path, "mcap", SPEC)
    monkeypatch.setattr(convert_many, "convert_log", _fail_if_called)
    out = tmp_path / "new" / "out"
    with pytest.raises(ConfigError, match=message):
        convert([log], out, **{"executor": "process", **kwargs})
    assert not (tmp_path / "new").exists()


def test_skip_bad_keys_failures_by_full_path(tmp_path: Path) -> None:
    def no_odom(topic, t, m):
        return None if topic == "/odom" else m

    good = sample_log(tmp_path, "mcap", SPEC, name="good")
    bad = [sample_log(tmp_path / folder, "mcap", SPEC, name="run", edit=no_odom) for folder in ("day1", "day2")]
    result = convert([bad[0], good, bad[1]], tmp_path / "out", skip_bad=True)
    assert sorted(result.failed) == sorted(str(p.absolute()) for p in bad)
    assert all("/odom" in why for why in result.failed.values())
    assert len(result.summaries) == 1


def test_failed_conversion_removes_the_folders_it_created(tmp_path: Path) -> None:
    log = tmp_path / "broken.mcap"
    log.write_bytes(b"not an mcap file at all")
    out = tmp_path / "made" / "for" / "out"
    with pytest.raises(CorruptLogError):
        convert([log], out)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["broken.mcap"]


def test_failed_conversion_keeps_parent_folders_that_existed(tmp_path: Path) -> None:
    log = tmp_path / "broken.mcap"
    log.write_bytes(b"not an mcap file at all")
    (tmp_path / "results").mkdir()
    with pytest.raises(CorruptLogError):
        convert([log], tmp_path / "results" / "new" / "out")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["broken.mcap", "results"]
    assert list((tmp_path / "results").iterdir()) == []


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_stale_staging_of_a_killed_conversion_is_removed(tmp_path: Path) -> None:
    log = sample_log(tmp_path, "mcap", SPEC)
    out = tmp_path / "out"
    stale = tmp_path / f".out.partial-{_dead_pid()}-k1ll3d"
    running = tmp_path / f".out.partial-{os.getpid()}-st1ll"
    foreign = tmp_path / ".out.partial-notapid"
    for folder in (stale, running, foreign):
        (folder / "part0").mkdir(parents=True)
    convert([log], out)
    assert not stale.exists()
    assert running.exists() and foreign.exists()
    assert load(out).meta.total_episodes == 1
