"""Every log format converts, and the dataset read back with LeRobot holds the known signals."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from convert_helpers import column, convert, frame_times_s, load, sample_log

from travdata.io import features as F
from travdata.io.convert.sample_log import (
    LOG_LATENCY_NS,
    SampleLogSpec,
    color_image,
    command,
    depth_image_mm,
    gyro,
    joint_position,
    odom_pose,
    odom_twist,
)

SPEC = SampleLogSpec(duration_s=4.0)
CASES = {
    # case id: (log format, ROS1 chunk compression, sample spec)
    "ros1": ("ros1", None, SPEC),
    "ros1-lz4": ("ros1", "lz4", SPEC),
    "ros1-bz2": ("ros1", "bz2", SPEC),
    "rosbag2-sqlite3": ("rosbag2", None, SPEC),
    "rosbag2-mcap": ("rosbag2-mcap", None, SPEC),
    "mcap-ros2": ("mcap", None, SPEC),
    "mcap-ros1": ("mcap-ros1", None, SPEC),
    "mcap-compressed-images": ("mcap", None, replace(SPEC, compressed_images=True)),
    "ros1-depth-32fc1": ("ros1", None, replace(SPEC, depth_encoding="32FC1")),
}


@pytest.fixture(scope="module", params=list(CASES))
def converted(request, tmp_path_factory):
    fmt, compression, spec = CASES[request.param]
    tmp = tmp_path_factory.mktemp(request.param.replace("-", "_"))
    log = sample_log(tmp, fmt, spec, compression=compression)
    out = tmp / "dataset"
    result = convert([log], out)
    return request.param, out, result, load(out)


def test_frame_count_follows_duration_and_fps(converted) -> None:
    _fmt, _out, result, dataset = converted
    start_s = LOG_LATENCY_NS / 1e9  # /cmd_vel has no header: the grid starts at its first log time
    last_camera_s = (np.floor(SPEC.duration_s * SPEC.camera_hz - 1e-9)) / SPEC.camera_hz
    expected = int(np.floor((last_camera_s - start_s) * 5.0 + 1e-9)) + 1
    assert len(dataset) == expected
    assert result.summaries[0].frames == expected
    assert dataset.meta.total_episodes == 1


def test_velocity_and_pose_are_interpolated_exactly(converted) -> None:
    _fmt, out, _result, dataset = converted
    t = frame_times_s(out, dataset)
    np.testing.assert_allclose(column(dataset, F.VELOCITY), odom_twist(t), atol=1e-5)
    np.testing.assert_allclose(column(dataset, F.POSE), odom_pose(t), atol=1e-5)
    np.testing.assert_allclose(column(dataset, F.IMU_ANGULAR_VELOCITY), gyro(t), atol=1e-5)
    np.testing.assert_allclose(column(dataset, F.JOINT_POSITION), joint_position(t), atol=1e-5)


def test_command_holds_the_last_value(converted) -> None:
    _fmt, out, _result, dataset = converted
    t = frame_times_s(out, dataset)
    # /cmd_vel has no header, so it is timed by log time; frames fall exactly on command times, and the
    # 10 us nudge absorbs the float32 rounding of LeRobot's timestamps.
    expected = command(t - LOG_LATENCY_NS / 1e9 + 1e-5)
    np.testing.assert_allclose(column(dataset, F.ACTION), expected, atol=1e-6)


def test_custom_ground_truth_type_decodes(converted) -> None:
    _fmt, out, _result, dataset = converted
    t = frame_times_s(out, dataset)
    on_pool = column(dataset, F.GT_ON_POOL)[:, 0]
    np.testing.assert_array_equal(on_pool, (np.floor(t + 1e-9).astype(int) % 2).astype(float))
    np.testing.assert_allclose(column(dataset, F.GT_FRICTION)[:, 0], 0.8, atol=1e-6)


def test_depth_within_quantisation_step(converted) -> None:
    _fmt, out, _result, dataset = converted
    t = frame_times_s(out, dataset)
    from travdata.io.convert.convert_many import read_provenance

    step = read_provenance(out)["depth"]["step_m"]
    for i in (0, len(dataset) // 2, len(dataset) - 1):
        k = round(t[i] * SPEC.camera_hz)
        got = dataset[i][F.DEPTH].numpy()[0]
        want_mm = depth_image_mm(k, SPEC.height, SPEC.width).astype(np.float64)
        valid = want_mm > 0
        assert np.abs(got[valid] - want_mm[valid] / 1000.0).max() <= step / 2 + 1e-4
        assert np.all(got[~valid] == 0.0)  # invalid pixels are stored as 0 m


def test_colour_within_codec_tolerance(converted) -> None:
    _fmt, out, _result, dataset = converted
    t = frame_times_s(out, dataset)
    for i in (0, len(dataset) - 1):
        k = round(t[i] * SPEC.camera_hz)
        got = dataset[i][F.RGB].numpy().transpose(1, 2, 0) * 255.0
        want = color_image(k, SPEC.height, SPEC.width).astype(np.float64)
        assert np.abs(got - want).mean() < 6.0
        wrong = color_image(k + 3, SPEC.height, SPEC.width).astype(np.float64)
        assert np.abs(got - wrong).mean() > np.abs(got - want).mean() + 3.0  # it is this frame, not a neighbour


def test_parquet_loads_with_hf_datasets(converted) -> None:
    import datasets

    _fmt, out, _result, dataset = converted
    loaded = datasets.load_dataset("parquet", data_files=str(out / "data" / "*" / "*.parquet"), split="train")
    assert len(loaded) == len(dataset)
    assert F.VELOCITY in loaded.column_names and F.ACTION in loaded.column_names


def test_provenance_records_sources_mapping_and_version(converted) -> None:
    from travdata import __version__
    from travdata.io.convert.convert_many import read_provenance

    _fmt, out, _result, _dataset = converted
    from travdata.schemas import validate

    meta = read_provenance(out)
    validate(meta, "conversion_meta", str(out))
    assert meta["travdata_version"] == __version__
    assert meta["mapping"]["name"] == "go1"
    assert meta["logs"][0]["files"][0].endswith(("log.bag", "log.mcap", "log"))
