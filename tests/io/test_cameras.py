"""Cameras as a robot has them: any number in the mapping, intrinsics from CameraInfo in meta/info.json.

Logs are the sample log plus a second MCAP in the same folder (one log of split files) written with travdata's
log writer: an extra camera's images and CameraInfo topics, timed like the sample log. One simulator recording
checks the go1 preset end to end against the simulator's own pinhole model.
"""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from convert_helpers import convert, frame_times_s, load

from travdata.errors import ConfigError, CorruptLogError, TravdataError, UnknownMessageTypeError
from travdata.io import features as F
from travdata.io.convert.dataset_features import CAMERA_INFO
from travdata.io.convert.mapping import GO1, load_mapping
from travdata.io.convert.sample_log import LOG_LATENCY_NS, T0_NS, SampleLogSpec, write_sample_log
from travdata.io.decode import DecodeError, decode_camera_info
from travdata.io.logs.log_writer import LogWriter

SPEC = SampleLogSpec(duration_s=1.6, width=32, height=16)
FRONT = "/front/image_raw"
FRONT_INFO = "/front/camera_info"
FRONT_HZ = 10.0
K = (20.0, 0.0, 15.5, 0.0, 21.0, 7.5, 0.0, 0.0, 1.0)


def _camera_info(w: LogWriter, stamp_ns: int, width: int, height: int, k: tuple[float, ...]):
    ts = w.typestore.types
    p = np.hstack([np.reshape(k, (3, 3)), np.zeros((3, 1))]).reshape(-1)
    roi = ts["sensor_msgs/msg/RegionOfInterest"](x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
    return ts["sensor_msgs/msg/CameraInfo"](
        header=w.header(stamp_ns, "front_optical"), height=height, width=width, distortion_model="plumb_bob",
        d=np.array([0.1, -0.05, 0.0, 0.0, 0.01]), k=np.array(k, dtype=np.float64), r=np.eye(3).reshape(-1),
        p=p, binning_x=0, binning_y=0, roi=roi,
    )


def front_value(k: int) -> int:
    """The k-th extra-camera image is uniform with this value (rgb: grey level; depth: millimetres / 10)."""
    return 40 + 9 * k


def _write_extra(path: Path, *, kind: str | None = "rgb", info_topic: str | None = FRONT_INFO,
                 info_size: tuple[int, int] = (SPEC.width, SPEC.height), change_k_at: int | None = None) -> Path:
    """An MCAP with the extra camera's images (`kind`, None: none) and CameraInfo on `info_topic` (None: none)."""
    with LogWriter(path, "mcap") as w:
        ts = w.typestore.types
        for k in range(int(SPEC.duration_s * FRONT_HZ)):
            stamp = T0_NS + round(k * 1e9 / FRONT_HZ)
            if kind == "rgb":
                data = np.full((SPEC.height, SPEC.width, 3), front_value(k), np.uint8)
                img = ts["sensor_msgs/msg/Image"](header=w.header(stamp, "front"), height=SPEC.height,
                                                  width=SPEC.width, encoding="rgb8", is_bigendian=0,
                                                  step=SPEC.width * 3, data=data.reshape(-1))
                w.write(FRONT, "sensor_msgs/msg/Image", stamp + LOG_LATENCY_NS, img)
            elif kind == "depth":
                data = np.full((SPEC.height, SPEC.width), front_value(k) * 10, np.uint16)
                img = ts["sensor_msgs/msg/Image"](header=w.header(stamp, "front"), height=SPEC.height,
                                                  width=SPEC.width, encoding="16UC1", is_bigendian=0,
                                                  step=SPEC.width * 2, data=data.view(np.uint8).reshape(-1))
                w.write(FRONT, "sensor_msgs/msg/Image", stamp + LOG_LATENCY_NS, img)
            if info_topic is not None:
                intrinsics = K if change_k_at is None or k < change_k_at else (K[0] + 1.0, *K[1:])
                info = _camera_info(w, stamp, *info_size, intrinsics)
                w.write(info_topic, "sensor_msgs/msg/CameraInfo", stamp + LOG_LATENCY_NS, info)
    return path


def _log(tmp: Path, **extra) -> Path:
    folder = tmp / "run"
    write_sample_log(folder / "robot.mcap", "mcap", SPEC)
    _write_extra(folder / "extra.mcap", **extra)
    return folder


def _front_mapping(tmp: Path, kind: str) -> Path:
    path = tmp / "mapping.yaml"
    path.write_text(f"cameras:\n  front: {{kind: {kind}, topics: [{FRONT}], info: {FRONT_INFO}}}\n")
    return path


def _features(out: Path) -> dict:
    return json.loads((out / "meta" / "info.json").read_text())["features"]


# --- a third camera ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["rgb", "depth"])
def test_a_third_camera_is_its_own_feature_with_its_intrinsics(tmp_path: Path, kind: str) -> None:
    log = _log(tmp_path, kind=kind)
    out = tmp_path / "ds"
    result = convert([log], out, load_mapping(path=_front_mapping(tmp_path, kind)))
    feats = _features(out)
    front = "observation.images.front"
    assert [k for k in feats if k.startswith("observation.images.")] == [F.RGB, F.DEPTH, front]
    assert feats[front]["shape"] == [SPEC.height, SPEC.width, 3 if kind == "rgb" else 1]
    assert feats[front]["info"][CAMERA_INFO]["K"] == list(K)
    assert feats[front]["info"][CAMERA_INFO]["D"] == [0.1, -0.05, 0.0, 0.0, 0.01]
    assert feats[front]["info"][CAMERA_INFO]["frame_id"] == "front_optical"
    assert feats[front]["info"].get("is_depth_map", False) == (kind == "depth")
    assert CAMERA_INFO not in feats[F.RGB].get("info", {})  # the sample log has no CameraInfo for go1's cameras
    assert result.summaries[0].camera_info == {front: feats[front]["info"][CAMERA_INFO]}
    assert result.summaries[0].topics["cameras.front"] == FRONT

    dataset = load(out)
    nearest = np.rint((frame_times_s(out, dataset) + 1e-9) * FRONT_HZ).astype(int)
    for i in (0, len(dataset) // 2, len(dataset) - 1):
        image = np.asarray(dataset[i][front], dtype=np.float64)
        if kind == "rgb":
            assert image.shape == (3, SPEC.height, SPEC.width)
            assert abs(image.mean() * 255 - front_value(nearest[i])) < 3
        else:
            assert image.shape == (1, SPEC.height, SPEC.width)
            np.testing.assert_allclose(image, front_value(nearest[i]) / 100.0, atol=0.003)


def test_intrinsics_survive_merging_logs_and_lerobots_edit_tools(tmp_path: Path) -> None:
    from lerobot.datasets.dataset_tools import delete_episodes

    logs = []
    for name in ("a", "b"):
        folder = tmp_path / name
        write_sample_log(folder / "robot.mcap", "mcap", SPEC)
        logs.append(_write_extra(folder / "extra.mcap", kind="rgb").parent)
    out = tmp_path / "ds"
    convert(logs, out, load_mapping(path=_front_mapping(tmp_path, "rgb")))
    front = "observation.images.front"
    assert _features(out)[front]["info"][CAMERA_INFO]["K"] == list(K)
    delete_episodes(load(out), [0], output_dir=tmp_path / "deleted", repo_id="local/deleted")
    assert _features(tmp_path / "deleted")[front]["info"][CAMERA_INFO] == _features(out)[front]["info"][CAMERA_INFO]


def test_a_missing_optional_camera_leaves_its_feature_out(tmp_path: Path) -> None:
    log = _log(tmp_path, kind=None, info_topic=None)
    out = tmp_path / "ds"
    convert([log], out, load_mapping(path=_front_mapping(tmp_path, "rgb")))
    assert "observation.images.front" not in _features(out)


# --- intrinsics of the go1 cameras --------------------------------------------------------------------------


def test_go1_reads_the_colour_cameras_info_when_the_log_has_it(tmp_path: Path) -> None:
    log = _log(tmp_path, kind=None, info_topic="/camera/color/camera_info")
    out = tmp_path / "ds"
    convert([log], out)
    feats = _features(out)
    assert feats[F.RGB]["info"][CAMERA_INFO]["K"] == list(K)
    assert feats[F.RGB]["info"][CAMERA_INFO]["width"] == SPEC.width
    assert CAMERA_INFO not in feats[F.DEPTH]["info"] and feats[F.DEPTH]["info"]["is_depth_map"] is True


def test_a_sim_log_stores_the_simulators_pinhole_intrinsics(tmp_path: Path) -> None:
    mujoco = pytest.importorskip("mujoco")
    from travdata.sim.camera import CameraConfig
    from travdata.sim.record import pinhole_intrinsics, record
    from travdata.sim.robot import HEAD_CAMERA, robot_mjcf

    camera = CameraConfig(width=40, height=24)
    log = tmp_path / "sim.mcap"
    record(log, scene="sparse", seconds=1.0, camera=camera)
    out = tmp_path / "ds"
    result = convert([log], out)
    model = mujoco.MjModel.from_xml_string(robot_mjcf())
    fovy = float(model.cam_fovy[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, HEAD_CAMERA)])
    want = pinhole_intrinsics(fovy, camera.width, camera.height).reshape(-1)
    feats = _features(out)
    for feature in (F.RGB, F.DEPTH):
        stored = feats[feature]["info"][CAMERA_INFO]
        np.testing.assert_allclose(stored["K"], want, rtol=1e-12)
        assert (stored["width"], stored["height"]) == (camera.width, camera.height)
        assert result.summaries[0].camera_info[feature] == stored


# --- bad CameraInfo ------------------------------------------------------------------------------------------


def test_logs_with_different_calibrations_of_one_camera_are_one_line(tmp_path: Path) -> None:
    logs = []
    for name, change_k_at in (("a", None), ("b", 0)):  # log b's front camera has another K from its first message
        folder = tmp_path / name
        write_sample_log(folder / "robot.mcap", "mcap", SPEC)
        logs.append(_write_extra(folder / "extra.mcap", kind="rgb", change_k_at=change_k_at).parent)
    out = tmp_path / "ds"
    with pytest.raises(TravdataError) as info:
        convert(logs, out, load_mapping(path=_front_mapping(tmp_path, "rgb")))
    text = str(info.value)
    assert "\n" not in text and "observation.images.front different camera calibrations (K, P differ)" in text
    assert text.startswith("logs extra.mcap")
    assert not out.exists()


def test_calibration_changing_within_a_log_is_one_line(tmp_path: Path) -> None:
    log = _log(tmp_path, kind=None, info_topic="/camera/color/camera_info", change_k_at=5)
    out = tmp_path / "ds"
    with pytest.raises(CorruptLogError) as info:
        convert([log], out)
    text = str(info.value)
    assert "\n" not in text
    assert "topic /camera/color/camera_info at " in text and "K" in text and "changed within the log" in text
    assert not out.exists()


def test_a_camera_info_of_another_size_is_one_line(tmp_path: Path) -> None:
    log = _log(tmp_path, kind=None, info_topic="/camera/depth/camera_info", info_size=(64, 16))
    out = tmp_path / "ds"
    with pytest.raises(CorruptLogError) as info:
        convert([log], out)
    text = str(info.value)
    assert "\n" not in text
    assert "topic /camera/depth/camera_info at " in text and "64x16" in text and "32x16" in text
    assert "/camera/depth/image_rect_raw" in text
    assert not out.exists()


def test_an_info_topic_of_another_type_is_one_line(tmp_path: Path) -> None:
    log = _log(tmp_path, kind="rgb", info_topic=None)
    path = tmp_path / "mapping.yaml"
    path.write_text(f"roles:\n  color: {{info: {FRONT}}}\n")
    out = tmp_path / "ds"
    with pytest.raises(UnknownMessageTypeError) as info:
        convert([log], out, load_mapping(path=path))
    text = str(info.value)
    assert "\n" not in text and f"topic {FRONT}: a camera's info topic must carry sensor_msgs/msg/CameraInfo" in text
    assert not out.exists()


# --- the decoder ----------------------------------------------------------------------------------------------


def _info_message(ros1: bool, k: list[float]) -> SimpleNamespace:
    header = SimpleNamespace(stamp=SimpleNamespace(sec=3, nanosec=7), frame_id="cam")
    matrices = {"D": [0.0] * 5, "K": k, "R": list(np.eye(3).reshape(-1)), "P": [*k[:3], 0.0, *k[3:6], 0.0,
                                                                               *k[6:], 0.0]}
    if not ros1:
        matrices = {name.lower(): value for name, value in matrices.items()}
    return SimpleNamespace(header=header, width=4, height=2, distortion_model="plumb_bob", **matrices)


def test_ros1_and_ros2_spellings_decode_alike() -> None:
    k = [2.0, 0.0, 1.5, 0.0, 2.0, 0.5, 0.0, 0.0, 1.0]
    ros1, ros2 = decode_camera_info(_info_message(True, k)), decode_camera_info(_info_message(False, k))
    assert ros1.to_dict() == ros2.to_dict()
    assert tuple(k) == ros1.K and ros1.stamp_ns == 3_000_000_007 and ros1.frame_id == "cam"


@pytest.mark.parametrize(("k", "match"), [([1.0] * 8, "K has 8 values, expected 9"),
                                          ([np.nan] + [1.0] * 8, "K has non-finite values")])
def test_a_malformed_intrinsic_matrix_is_refused(k: list[float], match: str) -> None:
    msg = _info_message(False, [1.0] * 9)
    msg.k = k
    with pytest.raises(DecodeError, match=match):
        decode_camera_info(msg)


# --- the mapping ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize(("text", "fragment"), [
    ("cameras:\n  rgb: {kind: rgb, topics: [/x]}\n", "which the color role writes"),
    ("cameras:\n  front: {kind: rgb, topics: [/camera/color/image_raw]}\n", "is mapped to roles color, camera front"),
    ("cameras:\n  front: {kind: rgb, topics: [/x], info: /camera/depth/camera_info}\n", "camera front"),
    ("roles:\n  odometry: {info: /odom_info}\n", "'info' was unexpected"),
    ("cameras:\n  Front: {kind: rgb, topics: [/x]}\n", "does not match"),
    ("cameras:\n  front: {kind: thermal, topics: [/x]}\n", "thermal"),
])
def test_a_bad_cameras_block_is_one_config_error(tmp_path: Path, text: str, fragment: str) -> None:
    path = tmp_path / "mapping.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=str(path)) as info:
        load_mapping(path=path)
    assert fragment in str(info.value) and "\n" not in str(info.value)


def test_info_on_a_role_that_is_no_camera_is_refused_in_python_too() -> None:
    roles = {**GO1.roles, "odometry": replace(GO1.roles["odometry"], info="/odom_info")}
    with pytest.raises(ConfigError, match=r"role 'odometry': info \(a CameraInfo topic\) belongs to cameras"):
        replace(GO1, roles=roles)


def test_a_camera_may_take_a_role_feature_name_when_that_role_is_disabled(tmp_path: Path) -> None:
    path = tmp_path / "mapping.yaml"
    path.write_text("roles:\n  color: {enabled: false}\n"
                    "cameras:\n  rgb: {kind: rgb, topics: [/camera/color/image_raw]}\n")
    sources = load_mapping(path=path).image_sources()
    assert {s.feature for s in sources.values()} == {F.RGB, F.DEPTH}
    assert sources["cameras.rgb"].kind == "rgb"


# --- convert inspect lists the cameras' calibrations ----------------------------------------------------------


def test_inspect_gives_each_camera_info_topics_intrinsics_and_each_raw_image_topics_size(tmp_path: Path) -> None:
    from travdata.cli.app import app
    from typer.testing import CliRunner

    from travdata.io.logs.log_inventory import inventory
    from travdata.io.logs.open_log import group_logs

    path = _write_extra(tmp_path / "extra.mcap", kind="rgb")
    (inv,) = [inventory(g) for g in group_logs([path])]
    topics = {t.topic: t for t in inv.topics}
    calibration = topics[FRONT_INFO].calibration
    assert calibration is not None and (calibration.width, calibration.height) == (SPEC.width, SPEC.height)
    assert (calibration.fx, calibration.fy, calibration.cx, calibration.cy) == (K[0], K[4], K[2], K[5])
    assert calibration.distortion_model == "plumb_bob" and calibration.frame_id == "front_optical"
    assert topics[FRONT].image_size == (SPEC.width, SPEC.height) and topics[FRONT].calibration is None
    assert topics[FRONT_INFO].image_size is None and topics[FRONT_INFO].image_encoding is None

    runner = CliRunner()
    shown = runner.invoke(app, ["convert", "inspect", str(path)], env={"COLUMNS": "200"})
    assert shown.exit_code == 0, shown.output
    assert f"camera calibration {FRONT_INFO}: 32x16 plumb_bob, fx 20.00 fy 21.00 cx 15.50 cy 7.50" in shown.output
    assert "rgb8 32x16" in shown.output
    as_json = runner.invoke(app, ["convert", "inspect", "--json", str(path)])
    (record,) = json.loads(as_json.output)
    by_topic = {t["topic"]: t for t in record["topics"]}
    assert by_topic[FRONT]["image_size"] == [SPEC.width, SPEC.height]
    assert by_topic[FRONT_INFO]["calibration"]["fx"] == K[0]


def test_inventory_reads_ros1_spelled_calibrations_and_passes_over_a_broken_k() -> None:
    from travdata.io.logs.log_inventory import _calibration

    k = [500.0, 0.0, 320.0, 0.0, 501.0, 240.0, 0.0, 0.0, 1.0]
    ros1 = _calibration(_info_message(True, k))
    assert ros1 is not None and (ros1.fx, ros1.fy, ros1.cx, ros1.cy) == (500.0, 501.0, 320.0, 240.0)
    assert _calibration(_info_message(False, k)) == ros1
    assert _calibration(_info_message(True, k[:6])) is None
