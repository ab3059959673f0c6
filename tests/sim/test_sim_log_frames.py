"""Simulated logs place the camera as a robot's driver stack does: /tf, /tf_static, CameraInfo, the scene inside.

Each recording is read back with travdata's own reader (`open_log`) and checked against what the simulator had:
the camera pose MuJoCo used to render each image, the depth it measured, the scene spec it built. The frame
messages go through `LogWriter`, whose latched topics and metadata are checked in each of its formats.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import mujoco
import numpy as np
import pandas as pd
import pytest
import yaml
from helpers.mcap_copy import copy_mcap
from mcap.reader import make_reader
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability
from rosbags.typesys import Stores, get_typestore

from travdata.errors import ConfigError
from travdata.io.convert.convert_log import ConvertOptions
from travdata.io.convert.convert_many import convert_logs, read_provenance
from travdata.io.convert.mapping import load_mapping
from travdata.io.logs.log_writer import LogWriter
from travdata.io.logs.msgs import TF_MESSAGE_TYPE
from travdata.io.logs.open_log import discover_log, group_logs, open_log
from travdata.sim import camera as camera_module
from travdata.sim.record import (
    FRAME_BASE,
    FRAME_CAMERA,
    FRAME_ODOM,
    FRAME_OPTICAL,
    SCENE_METADATA,
    STAMP_OFFSET_NS,
    read_scene_info,
    record,
    sidecar_path,
)
from travdata.sim.robot import TRUNK_BODY
from travdata.sim.scene import SceneSpec, generate_scene

SECONDS = 1.4
OUT_NAMES = {"mcap": "run.mcap", "rosbag2": "run", "ros1": "run.bag"}
IMAGE_TOPICS = ("/camera/color/image_raw", "/camera/depth/image_rect_raw")
INFO_TOPICS = ("/camera/color/camera_info", "/camera/depth/camera_info")
POSE_ATOL = 1e-6
"""Metres and rotation-matrix entries: the log stores float64, so only quaternion round-off separates them."""
MUJOCO_TO_OPTICAL = np.diag([1.0, -1.0, -1.0])
"""A MuJoCo camera looks along -z with y up; the ROS optical frame looks along +z with y down."""


def _stamp_ns(header: object) -> int:
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec  # type: ignore[attr-defined]


SNAPSHOT_NS = STAMP_OFFSET_NS + 200_000_000
"""The image stamp (0.2 s of simulation time) at which the simulator's whole state is kept for ray casting."""


class _Seen:
    """What the simulator's camera had at each render: pose (world) by image stamp, fov, size, one full state."""

    def __init__(self) -> None:
        self.poses: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.fovy_deg = 0.0
        self.size = (0, 0)
        self.model: object = None
        self.snapshot: object = None
        """A copy of MjData at the render stamped SNAPSHOT_NS (kinematics of that instant)."""


@pytest.fixture(scope="module", params=sorted(OUT_NAMES))
def recording(
    request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory
) -> tuple[str, Path, _Seen, dict]:
    fmt = request.param
    out = tmp_path_factory.mktemp(fmt) / OUT_NAMES[fmt]
    seen = _Seen()
    original = camera_module.RGBDCamera.render

    def spying_render(self: camera_module.RGBDCamera, data: object) -> camera_module.RGBDFrame:
        # After mj_step the camera pose belongs to the state one physics tick earlier; the recorder stamps
        # images with that earlier time (see travdata.sim.record), so key the pose by it.
        tick_ns = round(float(self.model.opt.timestep) * 1e9)  # type: ignore[attr-defined]
        stamp = STAMP_OFFSET_NS + round(float(data.time) * 1e9) - tick_ns  # type: ignore[attr-defined]
        cam = self._cam
        seen.poses[stamp] = (
            np.array(data.cam_xpos[cam], dtype=np.float64),  # type: ignore[attr-defined]
            np.array(data.cam_xmat[cam], dtype=np.float64).reshape(3, 3),  # type: ignore[attr-defined]
        )
        seen.fovy_deg = float(self.model.cam_fovy[cam])  # type: ignore[attr-defined]
        seen.size = (self.config.width, self.config.height)
        seen.model = self.model
        if stamp == SNAPSHOT_NS:
            seen.snapshot = copy.copy(data)
        return original(self, data)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(camera_module.RGBDCamera, "render", spying_render)
        record(out, scene="sparse", demonstrator="human", seconds=SECONDS, fmt=fmt, seed=3)
    wanted = ("/tf", "/tf_static", "/odom", *IMAGE_TOPICS, *INFO_TOPICS)
    messages: dict[str, list] = {topic: [] for topic in wanted}
    with open_log(discover_log(out)) as reader:
        assert reader.unreadable_topics() == {}
        for m in reader.messages(wanted):
            messages[m.topic].append(m.decode())
    return fmt, out, seen, messages


def _pose(transform: object) -> np.ndarray:
    """A geometry_msgs/Transform as a (4, 4) homogeneous matrix."""
    t, q = transform.translation, transform.rotation  # type: ignore[attr-defined]
    x, y, z, w = q.x, q.y, q.z, q.w
    rot = np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])
    pose = np.eye(4)
    pose[:3, :3], pose[:3, 3] = rot, (t.x, t.y, t.z)
    return pose


def test_static_frames_form_the_camera_chain(recording: tuple[str, Path, _Seen, dict]) -> None:
    _fmt, _out, _seen, messages = recording
    (static,) = messages["/tf_static"]
    parent_of = {tf.child_frame_id: tf.header.frame_id for tf in static.transforms}
    parent_of |= {tf.child_frame_id: tf.header.frame_id for m in messages["/tf"] for tf in m.transforms}
    chain = [FRAME_OPTICAL]
    while chain[-1] in parent_of:
        chain.append(parent_of[chain[-1]])
    assert chain == [FRAME_OPTICAL, FRAME_CAMERA, FRAME_BASE, FRAME_ODOM]


def test_dynamic_tf_follows_odometry_at_the_control_rate(recording: tuple[str, Path, _Seen, dict]) -> None:
    _fmt, _out, _seen, messages = recording
    tf = [m.transforms[0] for m in messages["/tf"]]
    odom = messages["/odom"]
    assert [_stamp_ns(t.header) for t in tf] == [_stamp_ns(o.header) for o in odom]
    assert {(t.header.frame_id, t.child_frame_id) for t in tf} == {(FRAME_ODOM, FRAME_BASE)}
    assert {(o.header.frame_id, o.child_frame_id) for o in odom} == {(FRAME_ODOM, FRAME_BASE)}
    p = odom[-1].pose.pose.position
    assert (tf[-1].transform.translation.x, tf[-1].transform.translation.y) == (p.x, p.y)
    gaps_ms = np.diff([_stamp_ns(t.header) for t in tf]) / 1e6
    assert np.allclose(gaps_ms, 20.0)


def test_transform_chain_composes_to_the_simulated_camera_pose(recording: tuple[str, Path, _Seen, dict]) -> None:
    """odom -> base_link (at an image's stamp) -> camera_link -> optical equals MuJoCo's camera pose then."""
    _fmt, _out, seen, messages = recording
    (static,) = messages["/tf_static"]
    by_child = {tf.child_frame_id: _pose(tf.transform) for tf in static.transforms}
    base_at = {_stamp_ns(m.transforms[0].header): _pose(m.transforms[0].transform) for m in messages["/tf"]}
    image_stamps = {_stamp_ns(m.header) for m in messages["/camera/color/image_raw"]}
    common = sorted(image_stamps & set(base_at) & set(seen.poses))  # 15 Hz images meet 50 Hz /tf every 0.2 s
    assert len(common) >= 5
    for stamp in common:
        world_from_optical = base_at[stamp] @ by_child[FRAME_CAMERA] @ by_child[FRAME_OPTICAL]
        position, rotation = seen.poses[stamp]
        np.testing.assert_allclose(world_from_optical[:3, 3], position, atol=POSE_ATOL)
        np.testing.assert_allclose(world_from_optical[:3, :3], rotation @ MUJOCO_TO_OPTICAL, atol=POSE_ATOL)


def test_camera_link_follows_the_ros_body_convention(recording: tuple[str, Path, _Seen, dict]) -> None:
    """camera_link: x along the optical axis (optical z), y left (optical -x), z up (optical -y)."""
    _fmt, _out, _seen, messages = recording
    (static,) = messages["/tf_static"]
    link_from_optical = {tf.child_frame_id: _pose(tf.transform) for tf in static.transforms}[FRAME_OPTICAL]
    np.testing.assert_allclose(link_from_optical[:3, :3] @ [0, 0, 1], [1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(link_from_optical[:3, :3] @ [1, 0, 0], [0, -1, 0], atol=1e-12)
    np.testing.assert_allclose(link_from_optical[:3, 3], 0.0, atol=0)


@pytest.mark.parametrize("topic", INFO_TOPICS)
def test_camera_info_is_the_pinhole_of_the_simulated_camera(
    recording: tuple[str, Path, _Seen, dict], topic: str
) -> None:
    fmt, _out, seen, messages = recording
    infos = messages[topic]
    images = messages[IMAGE_TOPICS[INFO_TOPICS.index(topic)]]
    assert [_stamp_ns(i.header) for i in infos] == [_stamp_ns(m.header) for m in images]
    info = infos[-1]
    k, p, d, r = (info.K, info.P, info.D, info.R) if fmt == "ros1" else (info.k, info.p, info.d, info.r)
    width, height = seen.size
    f = (height / 2) / np.tan(np.deg2rad(seen.fovy_deg) / 2)
    expected_k = np.array([[f, 0, (width - 1) / 2], [0, f, (height - 1) / 2], [0, 0, 1]])
    np.testing.assert_allclose(np.reshape(k, (3, 3)), expected_k, rtol=1e-12)
    np.testing.assert_allclose(np.reshape(p, (3, 4)), np.hstack([expected_k, np.zeros((3, 1))]), rtol=1e-12)
    assert (info.width, info.height, info.distortion_model) == (width, height, "plumb_bob")
    assert info.header.frame_id == FRAME_OPTICAL
    assert not np.any(d) and np.array_equal(np.reshape(r, (3, 3)), np.eye(3))


def test_depth_image_is_what_camera_info_and_tf_predict(recording: tuple[str, Path, _Seen, dict]) -> None:
    """Cast a ray through every pixel as a ROS user would (K^-1 (u, v, 1), rotated by the /tf chain) into the
    simulator's scene at one image's instant: the distances along the optical axis are the logged depth image.
    A principal point off by half a pixel moves the rays by ~0.7 degrees and changes most depths by centimetres.
    """
    fmt, _out, seen, messages = recording
    assert seen.snapshot is not None
    (static,) = messages["/tf_static"]
    by_child = {tf.child_frame_id: _pose(tf.transform) for tf in static.transforms}
    base = next(_pose(m.transforms[0].transform) for m in messages["/tf"] if _stamp_ns(m.transforms[0].header)
                == SNAPSHOT_NS)
    world_from_optical = base @ by_child[FRAME_CAMERA] @ by_child[FRAME_OPTICAL]
    info = next(m for m in messages["/camera/depth/camera_info"] if _stamp_ns(m.header) == SNAPSHOT_NS)
    image = next(m for m in messages["/camera/depth/image_rect_raw"] if _stamp_ns(m.header) == SNAPSHOT_NS)
    raw = image.data if isinstance(image.data, bytes) else np.asarray(image.data, np.uint8).tobytes()  # MCAP: bytes
    logged_mm = np.frombuffer(raw, "<u2").reshape(image.height, image.width)
    k = np.reshape(info.K if fmt == "ros1" else info.k, (3, 3))
    u, v = np.meshgrid(np.arange(image.width, dtype=float), np.arange(image.height, dtype=float))
    rays = np.stack([u.ravel(), v.ravel(), np.ones(u.size)], axis=1) @ np.linalg.inv(k).T  # optical z = 1
    model, data = seen.model, seen.snapshot
    trunk = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, TRUNK_BODY)
    origin = world_from_optical[:3, 3].copy()
    geom = np.zeros(1, dtype=np.int32)
    depth_m = np.zeros(len(rays))
    for i, ray in enumerate(rays):
        direction = world_from_optical[:3, :3] @ (ray / np.linalg.norm(ray))
        dist = mujoco.mj_ray(model, data, origin, direction, None, 1, trunk, geom)
        depth_m[i] = dist / np.linalg.norm(ray) if dist >= 0 else 0.0  # along the optical axis
    depth_m[depth_m > 10.0] = 0.0  # the camera's range (CameraConfig.max_depth_m)
    predicted_mm = np.rint(depth_m * 1000).reshape(logged_mm.shape)
    assert np.array_equal(predicted_mm > 0, logged_mm > 0)
    assert np.abs(predicted_mm - logged_mm).max() <= 1  # millimetre rounding of the 16UC1 image
    assert (logged_mm > 0).mean() > 0.5  # the view holds mostly ground, not sky


@pytest.mark.parametrize("topic", IMAGE_TOPICS)
def test_images_are_in_the_optical_frame(recording: tuple[str, Path, _Seen, dict], topic: str) -> None:
    _fmt, _out, _seen, messages = recording
    assert messages[topic] and {m.header.frame_id for m in messages[topic]} == {FRAME_OPTICAL}


def test_frame_types_decode_with_the_standard_typestore(recording: tuple[str, Path, _Seen, dict]) -> None:
    """The definitions written are the standard ones: ROS2 Humble's store decodes the CDR, ROS1 md5sums match."""
    fmt, out, _seen, _messages = recording
    wanted = {"/tf", "/tf_static", *INFO_TOPICS}
    with AnyReader([out]) as reader:
        connections = [c for c in reader.connections if c.topic in wanted]
        assert {c.topic for c in connections} == wanted
        if fmt == "ros1":
            md5 = {"tf2_msgs/msg/TFMessage": "94810edda583a504dfda3829e70d7eec",
                   "sensor_msgs/msg/CameraInfo": get_typestore(Stores.ROS1_NOETIC).generate_msgdef(
                       "sensor_msgs/msg/CameraInfo", ros_version=1)[1]}
            assert {c.msgtype: c.digest for c in connections} == md5
            return
        humble = get_typestore(Stores.ROS2_HUMBLE)
        for conn, _t, raw in reader.messages(connections=connections):
            assert humble.deserialize_cdr(raw, conn.msgtype).__msgtype__ == conn.msgtype


def _stored_scene(fmt: str, out: Path) -> dict[str, str] | None:
    """The scene metadata as the format stores it, read with that format's own tools (None: no place for it)."""
    if fmt == "mcap":
        with out.open("rb") as stream:
            return {m.name: m.metadata for m in make_reader(stream).iter_metadata()}[SCENE_METADATA]
    if fmt == "rosbag2":
        custom = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]["custom_data"]
        return {k.removeprefix(SCENE_METADATA + "/"): v for k, v in custom.items()}
    return None


def test_scene_spec_travels_inside_the_log_where_the_format_has_room(
    recording: tuple[str, Path, _Seen, dict],
) -> None:
    """MCAP: a Metadata record; rosbag2: metadata.yaml custom_data; a ROS1 bag has neither (sidecar only)."""
    fmt, out, _seen, _messages = recording
    stored = _stored_scene(fmt, out)
    if fmt == "ros1":
        assert stored is None and sidecar_path(out).exists()
        return
    assert stored is not None
    assert SceneSpec.from_dict(json.loads(stored["scene"])) == generate_scene("sparse")
    assert json.loads(stored["recording"])["seed"] == 3


def test_scene_info_is_read_from_inside_the_log_without_the_sidecar(
    recording: tuple[str, Path, _Seen, dict], tmp_path: Path
) -> None:
    """MCAP and rosbag2 carry the scene inside; a ROS1 bag has no metadata records and needs the sidecar."""
    fmt, out, _seen, _messages = recording
    with_sidecar = read_scene_info(out)
    assert SceneSpec.from_dict(with_sidecar["scene"]) == generate_scene("sparse")
    sidecar = sidecar_path(out)
    moved = tmp_path / sidecar.name
    sidecar.rename(moved)
    try:
        if fmt == "ros1":
            with pytest.raises(ConfigError, match=r"no travdata\.scene metadata inside and no run\.bag\.scene\.json"):
                read_scene_info(out)
        else:
            assert read_scene_info(out) == with_sidecar
    finally:
        moved.rename(sidecar)


FRAME_TOPICS = ("/tf", "/tf_static", *INFO_TOPICS)


def _frames(dataset: Path) -> pd.DataFrame:
    files = sorted((dataset / "data").rglob("*.parquet"))
    return pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)


@pytest.mark.slow
def test_conversion_skips_the_frame_topics_and_is_unchanged(tmp_path: Path) -> None:
    """`convert logs` with the go1 preset gives the same frames with or without /tf, /tf_static, CameraInfo; the
    only difference is the cameras' intrinsics, which go1 reads from CameraInfo into the image features' info."""
    log = tmp_path / "run.mcap"
    record(log, scene="sparse", demonstrator="human", seconds=2.0, seed=2)
    bare = tmp_path / "bare.mcap"
    copy_mcap(log, bare, drop=FRAME_TOPICS, log_time_order=False)
    with open_log(discover_log(bare)) as reader:
        assert not set(reader.topics()) & set(FRAME_TOPICS)
    options = ConvertOptions(fps=5.0)
    with_frames = convert_logs(group_logs([log]), tmp_path / "ds", load_mapping(), options, executor="inline")
    without = convert_logs(group_logs([bare]), tmp_path / "ds_bare", load_mapping(), options, executor="inline")
    assert not with_frames.failed and not without.failed
    info, info_bare = (json.loads((tmp_path / d / "meta" / "info.json").read_text()) for d in ("ds", "ds_bare"))
    for feature in ("observation.images.rgb", "observation.images.depth"):
        assert "camera_info" in info["features"][feature]["info"]
        assert "camera_info" not in info_bare["features"][feature]["info"]
        del info["features"][feature]["info"]["camera_info"]
    assert info["features"] == info_bare["features"] and info["total_frames"] == info_bare["total_frames"] >= 10
    pd.testing.assert_frame_equal(_frames(tmp_path / "ds"), _frames(tmp_path / "ds_bare"))
    (summary,) = read_provenance(tmp_path / "ds")["logs"]
    assert summary["skipped_topics"] == {}  # every frame topic decodes; /tf and /tf_static are unmapped


WRITER_SUFFIX = {"mcap": ".mcap", "mcap-ros1": ".mcap", "rosbag2": "", "rosbag2-mcap": "", "ros1": ".bag"}


def _latched_topics(fmt: str, path: Path) -> set[str]:
    """Topics the log marks latched, read with each format's own library."""
    if fmt in ("mcap", "mcap-ros1"):
        with path.open("rb") as stream:
            channels = make_reader(stream).get_summary().channels.values()
        key, wanted = ("latching", "1") if fmt == "mcap-ros1" else ("offered_qos_profiles", "durability: 1")
        return {c.topic for c in channels if wanted in c.metadata.get(key, "")}
    with AnyReader([path]) as reader:
        if fmt == "ros1":
            return {c.topic for c in reader.connections if c.ext.latching == 1}
        return {
            c.topic
            for c in reader.connections
            if any(q.durability == QosDurability.TRANSIENT_LOCAL for q in c.ext.offered_qos_profiles)
        }


@pytest.mark.parametrize("fmt", sorted(WRITER_SUFFIX))
def test_log_writer_writes_latched_tf_and_metadata_in_every_format(tmp_path: Path, fmt: str) -> None:
    """The recorder's frame messages go through LogWriter, which handles them in each of its formats."""
    path = tmp_path / f"log{WRITER_SUFFIX[fmt]}"
    with LogWriter(path, fmt) as w:
        vec = w.msg("geometry_msgs/msg/Vector3", x=0.1, y=0.0, z=0.2)
        rot = w.msg("geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=0.0, w=1.0)
        tf = w.msg("geometry_msgs/msg/TransformStamped", header=w.header(STAMP_OFFSET_NS, FRAME_BASE),
                   child_frame_id=FRAME_CAMERA, transform=w.msg("geometry_msgs/msg/Transform", translation=vec,
                                                                rotation=rot))
        w.write("/tf_static", TF_MESSAGE_TYPE, STAMP_OFFSET_NS, w.msg(TF_MESSAGE_TYPE, transforms=[tf]), latched=True)
        w.write("/tf", TF_MESSAGE_TYPE, STAMP_OFFSET_NS + 1, w.msg(TF_MESSAGE_TYPE, transforms=[tf]))
        stored = w.add_metadata(SCENE_METADATA, {"scene": '{"name": "x"}'})
    assert stored == w.supports_metadata == (fmt != "ros1")
    assert _latched_topics(fmt, path) == {"/tf_static"}
    with open_log(discover_log(path)) as reader:
        assert reader.unreadable_topics() == {}
        decoded = [m.decode() for m in reader.messages(["/tf_static", "/tf"])]
    assert [m.transforms[0].child_frame_id for m in decoded] == [FRAME_CAMERA, FRAME_CAMERA]
    assert decoded[0].transforms[0].transform.translation.z == 0.2
