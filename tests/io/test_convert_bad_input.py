"""Bad input gets an error naming the file, topic and time, and leaves no dataset or partial folder behind."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest
import yaml
from convert_helpers import convert, load, sample_log

from travdata.errors import CorruptLogError, MissingTopicError, TravdataError, UnknownMessageTypeError
from travdata.io.convert.mapping import load_mapping
from travdata.io.convert.sample_log import T0_NS, SampleLogSpec

SPEC = SampleLogSpec(duration_s=3.0)


def assert_nothing_written(out: Path) -> None:
    assert not out.exists()
    leftovers = [p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}.partial")]
    assert leftovers == []


@pytest.mark.parametrize("fmt", ["ros1", "mcap", "rosbag2"])
def test_truncated_log(tmp_path: Path, fmt: str) -> None:
    log = sample_log(tmp_path, fmt, SPEC)
    target = next(log.glob("*.db3")) if log.is_dir() else log
    data = target.read_bytes()
    target.write_bytes(data[: len(data) // 2])
    out = tmp_path / "out"
    with pytest.raises(CorruptLogError) as err:
        convert([log], out)
    assert str(target.name) in str(err.value) or str(log) in str(err.value)
    assert_nothing_written(out)


@pytest.mark.parametrize(("fmt", "compression"), [("ros1", "bz2"), ("mcap-ros1", None)])
def test_corrupt_bytes_inside_a_chunk(tmp_path: Path, fmt: str, compression: str | None) -> None:
    # bz2 chunks and MCAP chunks carry checksums, so damage inside them is detectable (a raw ROS1 chunk is not).
    log = sample_log(tmp_path, fmt, SPEC, compression=compression)
    data = bytearray(log.read_bytes())
    middle = len(data) // 2
    data[middle:middle + 2000] = bytes(2000)
    log.write_bytes(bytes(data))
    out = tmp_path / "out"
    with pytest.raises(CorruptLogError) as err:
        convert([log], out)
    assert str(log) in str(err.value)
    assert_nothing_written(out)


def test_missing_required_topic_names_file_and_topic(tmp_path: Path) -> None:
    log = sample_log(tmp_path, "mcap", SPEC, edit=lambda topic, t, m: None if topic == "/odom" else m)
    out = tmp_path / "out"
    with pytest.raises(MissingTopicError) as err:
        convert([log], out)
    assert "/odom" in str(err.value) and str(log) in str(err.value)
    assert_nothing_written(out)


def test_unknown_message_type_names_topic_and_type(tmp_path: Path) -> None:
    log = sample_log(tmp_path, "mcap", SPEC)
    mapping_file = tmp_path / "mapping.yaml"
    # The IMU topic feeds odometry instead (imu disabled: one topic feeds one role).
    roles = {"odometry": {"topics": ["/imu/data"]}, "imu": {"enabled": False}}
    mapping_file.write_text(yaml.safe_dump({"roles": roles}))
    out = tmp_path / "out"
    with pytest.raises(UnknownMessageTypeError) as err:
        convert([log], out, mapping=load_mapping(path=mapping_file))
    assert "/imu/data" in str(err.value) and "sensor_msgs/msg/Imu" in str(err.value)
    assert_nothing_written(out)


def _shrink_image_at(stamp_s: float):
    target_ns = T0_NS + round(stamp_s * 1e9)

    def edit(topic: str, t_ns: int, msg):
        if topic == "/camera/color/image_raw" and abs(t_ns - target_ns) < 5_000_000:
            return replace(msg, data=msg.data[: len(msg.data) - 7])
        return msg

    return edit


def test_image_size_not_matching_encoding(tmp_path: Path) -> None:
    log = sample_log(tmp_path, "ros1", SPEC, edit=_shrink_image_at(1.2))
    out = tmp_path / "out"
    with pytest.raises(CorruptLogError) as err:
        convert([log], out)
    message = str(err.value)
    assert str(log) in message and "/camera/color/image_raw" in message and "t=1700000001.2" in message
    assert_nothing_written(out)


def test_empty_log(tmp_path: Path) -> None:
    log = sample_log(tmp_path, "mcap", SPEC, edit=lambda topic, t, m: None)
    out = tmp_path / "out"
    with pytest.raises(TravdataError) as err:
        convert([log], out)
    assert str(log) in str(err.value)
    assert_nothing_written(out)


def test_nan_in_odometry_names_the_time(tmp_path: Path) -> None:
    bad_ns = T0_NS + 1_500_000_000 + 2_000_000

    def edit(topic: str, t_ns: int, msg):
        if topic == "/odom" and t_ns == bad_ns:
            pose = replace(msg.pose.pose, position=replace(msg.pose.pose.position, x=float("nan")))
            return replace(msg, pose=replace(msg.pose, pose=pose))
        return msg

    log = sample_log(tmp_path, "rosbag2", SPEC, edit=edit)
    out = tmp_path / "out"
    with pytest.raises(CorruptLogError) as err:
        convert([log], out)
    assert "/odom" in str(err.value) and "t=1700000001.50" in str(err.value)
    assert_nothing_written(out)


def test_skip_bad_converts_the_good_logs(tmp_path: Path) -> None:
    good = sample_log(tmp_path, "mcap", SPEC, name="good")
    bad = sample_log(tmp_path, "mcap", SPEC, name="bad", edit=lambda topic, t, m: None if topic == "/odom" else m)
    out = tmp_path / "out"
    result = convert([good, bad], out, skip_bad=True)
    assert list(result.failed) == [str(bad)] and "/odom" in result.failed[str(bad)]
    assert len(load(out)) == result.summaries[0].frames > 0


def test_existing_output_is_not_touched(tmp_path: Path) -> None:
    log = sample_log(tmp_path, "mcap", SPEC)
    out = tmp_path / "out"
    out.mkdir()
    (out / "keep.txt").write_text("mine")
    with pytest.raises(TravdataError, match="already exists"):
        convert([log], out)
    assert (out / "keep.txt").read_text() == "mine"


def test_gap_starts_a_new_episode(tmp_path: Path) -> None:
    spec = replace(SampleLogSpec(duration_s=8.0), gap_start_s=3.0, gap_length_s=2.0)
    log = sample_log(tmp_path, "mcap", spec)
    out = tmp_path / "out"
    result = convert([log], out)
    summary = result.summaries[0]
    assert summary.episodes == 2
    assert load(out).meta.total_episodes == 2
    assert any(reason.startswith("gap") for reason in summary.dropped)


def test_stamps_running_backwards_are_reordered(tmp_path: Path) -> None:
    swap = {T0_NS + 1_000_000_000 + 2_000_000: -30_000_000}  # one odometry stamp jumps 30 ms back

    def edit(topic: str, t_ns: int, msg):
        if topic == "/odom" and t_ns in swap:
            stamp = msg.header.stamp
            new_ns = stamp.sec * 1_000_000_000 + stamp.nanosec + swap[t_ns]
            header = replace(msg.header, stamp=replace(stamp, sec=new_ns // 10**9, nanosec=new_ns % 10**9))
            return replace(msg, header=header)
        return msg

    log = sample_log(tmp_path, "mcap", SPEC, edit=edit)
    result = convert([log], tmp_path / "out")
    assert result.summaries[0].reordered == {"/odom": 1}
    assert result.summaries[0].frames > 0


def test_stale_signal_drops_frames_and_splits(tmp_path: Path) -> None:
    hole = (T0_NS + 1_000_000_000, T0_NS + 1_600_000_000)
    log = sample_log(tmp_path, "mcap", SampleLogSpec(duration_s=4.0),
                     edit=lambda topic, t, m: None if topic == "/odom" and hole[0] <= t < hole[1] else m)
    result = convert([log], tmp_path / "out")
    summary = result.summaries[0]
    assert summary.dropped.get("odometry stale", 0) >= 2
    assert summary.episodes == 2
    assert summary.worst_staleness_s["odometry"] <= 0.1


def test_time_source_log_uses_recorder_time(tmp_path: Path) -> None:
    log = sample_log(tmp_path, "mcap", SPEC)
    result = convert([log], tmp_path / "out", mapping=replace(load_mapping(), time_source="log"))
    summary = result.summaries[0]
    assert summary.episode_start_ns[0] == T0_NS + 2_000_000
    # In recorder time every topic is logged 2 ms after its stamp, so frames land on odometry samples exactly;
    # with header stamps (the default) the same frames sit 2 ms after one.
    assert summary.worst_staleness_s["odometry"] == 0.0
