"""Every decoder on messages as each real deserialiser yields them: rosbags ROS2 and ROS1 typestores,
mcap-ros2-support and mcap-ros1-support (genpy), after a real serialise / write and read back."""

from __future__ import annotations

import io
import math
import struct
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros1._vendor.genpy import dynamic as genpy_dynamic
from mcap_ros1.decoder import DecoderFactory as Ros1DecoderFactory
from mcap_ros1.writer import Writer as Ros1McapWriter
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory
from mcap_ros2.writer import Writer as Ros2McapWriter
from PIL import Image as PILImage
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.base import Nodetype

from travdata.io.decode import (
    decode_color,
    decode_depth_m,
    decoder_for,
    encode_compressed_depth,
    msgtype_of,
    stamp_ns,
)
from travdata.io.logs.msgs import CUSTOM_MSG_DEFINITIONS

FLAVOURS = ("rosbags-ros2", "rosbags-ros1", "mcap-ros2", "mcap-ros1")


def _typestore(store: Stores) -> Any:
    typestore = get_typestore(store)
    for name, text in CUSTOM_MSG_DEFINITIONS.items():
        typestore.register(get_types_from_msg(text, name))
    return typestore


TS2 = _typestore(Stores.ROS2_HUMBLE)
TS1 = _typestore(Stores.ROS1_NOETIC)
_NUMPY = {"float32": np.float32, "float64": np.float64, "uint8": np.uint8, "int8": np.int8}


def _default(base: str) -> Any:
    if base == "string":
        return ""
    if base == "bool":
        return False
    return 0.0 if base.startswith("float") else 0


def build(typestore: Any, msgtype: str, values: dict[str, Any]) -> Any:
    """Build a rosbags message object from a nested dict; missing fields take ROS defaults."""
    _, fields = typestore.fielddefs[msgtype]
    kwargs: dict[str, Any] = {}
    for name, (node, detail) in fields:
        given = name in values
        value = values.get(name)
        if node == Nodetype.NAME:
            kwargs[name] = build(typestore, detail, value or {})
        elif node == Nodetype.BASE:
            kwargs[name] = value if given else _default(detail[0])
        else:
            (sub_node, sub_detail), length = detail
            assert sub_node == Nodetype.BASE, "nested message arrays not needed here"
            base = sub_detail[0]
            if base == "string":
                kwargs[name] = list(value) if given else [""] * length
            else:
                kwargs[name] = np.asarray(value if given else np.zeros(length), dtype=_NUMPY[base])
    return typestore.types[msgtype](**kwargs)


def _as_plain(obj: Any) -> Any:
    """A rosbags object as nested dicts (numpy uint8 arrays as bytes, other arrays as lists)."""
    if hasattr(obj, "__dataclass_fields__"):
        return {name: _as_plain(getattr(obj, name)) for name in obj.__dataclass_fields__ if name != "__msgtype__"}
    if isinstance(obj, np.ndarray):
        return obj.tobytes() if obj.dtype == np.uint8 else obj.tolist()
    return obj


def _fill_genpy(target: Any, values: dict[str, Any]) -> None:
    for name, value in values.items():
        current = getattr(target, name)
        if isinstance(value, dict) and hasattr(current, "secs"):
            current.secs, current.nsecs = value["sec"], value["nanosec"]
        elif isinstance(value, dict):
            _fill_genpy(current, value)
        else:
            setattr(target, name, value)


def _read_back(buffer: io.BytesIO, factory: Any) -> Any:
    buffer.seek(0)
    decoded = [msg for _, _, _, msg in make_reader(buffer, decoder_factories=[factory]).iter_decoded_messages()]
    assert len(decoded) == 1
    return decoded[0]


def through(flavour: str, msgtype: str, values: dict[str, Any]) -> Any:
    """Serialise a message with a real writer of `flavour` and return what its deserialiser yields."""
    if flavour == "rosbags-ros2":
        msg = build(TS2, msgtype, values)
        return TS2.deserialize_cdr(TS2.serialize_cdr(msg, msgtype), msgtype)
    if flavour == "rosbags-ros1":
        msg = build(TS1, msgtype, values)
        return TS1.deserialize_ros1(TS1.serialize_ros1(msg, msgtype), msgtype)
    buffer = io.BytesIO()
    if flavour == "mcap-ros2":
        writer = Ros2McapWriter(buffer)
        schema = writer.register_msgdef(msgtype, TS2.generate_msgdef(msgtype, ros_version=2)[0])
        writer.write_message("/topic", schema, _as_plain(build(TS2, msgtype, values)), log_time=1)
        writer.finish()
        return _read_back(buffer, Ros2DecoderFactory())
    assert flavour == "mcap-ros1"
    ros1_name = msgtype.replace("/msg/", "/")
    cls = genpy_dynamic.generate_dynamic(ros1_name, TS1.generate_msgdef(msgtype, ros_version=1)[0])[ros1_name]
    msg = cls()
    _fill_genpy(msg, _as_plain(build(TS1, msgtype, values)))
    with Ros1McapWriter(buffer) as writer:
        writer.write_message("/topic", msg, log_time=1)
    return _read_back(buffer, Ros1DecoderFactory())


STAMP = {"sec": 1_700_000_123, "nanosec": 987_654_321}
STAMP_NS = 1_700_000_123_987_654_321
HEADER = {"stamp": STAMP, "frame_id": "odom"}

# ---------------------------------------------------------------- raw sensor_msgs/Image

RNG = np.random.default_rng(7)
HEIGHT, WIDTH = 4, 5
RGB = RNG.integers(0, 256, (HEIGHT, WIDTH, 3), dtype=np.uint8)
ALPHA = RNG.integers(0, 256, (HEIGHT, WIDTH, 1), dtype=np.uint8)
GREY8 = RNG.integers(0, 256, (HEIGHT, WIDTH), dtype=np.uint8)
GREY16 = RNG.integers(0, 65536, (HEIGHT, WIDTH), dtype=np.uint16)
DEPTH_MM = RNG.integers(1, 12000, (HEIGHT, WIDTH), dtype=np.uint16)
DEPTH_MM[0, :2] = 0
DEPTH_M = RNG.uniform(0.2, 8.0, (HEIGHT, WIDTH)).astype(np.float32)
DEPTH_M[1, :4] = [0.0, np.nan, np.inf, -1.0]


def _mm_to_m(mm: np.ndarray) -> np.ndarray:
    metres = mm.astype(np.float32) * np.float32(0.001)
    metres[mm == 0] = np.nan
    return metres


def _valid_m(metres: np.ndarray) -> np.ndarray:
    return np.where(np.isfinite(metres) & (metres > 0), metres, np.nan).astype(np.float32)


# encoding -> (pixel values as stored, decoder, expected output)
RAW_CASES: dict[str, tuple[np.ndarray, Any, np.ndarray]] = {
    "rgb8": (RGB, decode_color, RGB),
    "bgr8": (RGB[:, :, ::-1], decode_color, RGB),
    "rgba8": (np.concatenate([RGB, ALPHA], axis=2), decode_color, RGB),
    "bgra8": (np.concatenate([RGB[:, :, ::-1], ALPHA], axis=2), decode_color, RGB),
    "mono8": (GREY8, decode_color, np.repeat(GREY8[:, :, None], 3, axis=2)),
    "mono16": (GREY16, decode_color, np.repeat((GREY16 >> 8).astype(np.uint8)[:, :, None], 3, axis=2)),
    "16UC1": (DEPTH_MM, decode_depth_m, _mm_to_m(DEPTH_MM)),
    "32FC1": (DEPTH_M, decode_depth_m, _valid_m(DEPTH_M)),
}


def raw_image(encoding: str, pixels: np.ndarray, pad: int = 0, bigendian: bool = False) -> dict[str, Any]:
    """Fields of a sensor_msgs/Image holding `pixels`, each row followed by `pad` junk bytes."""
    height, width = pixels.shape[:2]
    values = pixels.astype(pixels.dtype.newbyteorder(">" if bigendian else "<"))
    rows = values.reshape(height, -1).view(np.uint8).reshape(height, -1)
    junk = np.full((height, pad), 0xAB, np.uint8)
    data = np.concatenate([rows, junk], axis=1)
    return {
        "header": HEADER,
        "height": height,
        "width": width,
        "encoding": encoding,
        "is_bigendian": int(bigendian),
        "step": data.shape[1],
        "data": data.reshape(-1),
    }


def assert_image(found: np.ndarray, expected: np.ndarray) -> None:
    assert found.shape == expected.shape and found.dtype == expected.dtype
    np.testing.assert_array_equal(found, expected)  # NaN positions must match too
    assert found.flags.writeable and found.flags.c_contiguous


@pytest.mark.parametrize("flavour", FLAVOURS)
@pytest.mark.parametrize("encoding", list(RAW_CASES))
def test_raw_image_round_trips(flavour: str, encoding: str) -> None:
    pixels, decode, expected = RAW_CASES[encoding]
    msg = through(flavour, "sensor_msgs/msg/Image", raw_image(encoding, pixels))
    assert_image(decode(msg), expected)


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_mono16_image_decodes_as_depth_in_millimetres(flavour: str) -> None:
    msg = through(flavour, "sensor_msgs/msg/Image", raw_image("mono16", DEPTH_MM))
    assert_image(decode_depth_m(msg), _mm_to_m(DEPTH_MM))


@pytest.mark.parametrize("flavour", ["rosbags-ros2", "mcap-ros1"])
@pytest.mark.parametrize("pad", [1, 3, 64])
@pytest.mark.parametrize("encoding", list(RAW_CASES))
def test_raw_image_honours_step_padding(flavour: str, pad: int, encoding: str) -> None:
    pixels, decode, expected = RAW_CASES[encoding]
    msg = through(flavour, "sensor_msgs/msg/Image", raw_image(encoding, pixels, pad=pad))
    assert msg.step == pixels.shape[1] * pixels.dtype.itemsize * (pixels.shape[2] if pixels.ndim == 3 else 1) + pad
    assert_image(decode(msg), expected)


@pytest.mark.parametrize("flavour", FLAVOURS)
@pytest.mark.parametrize("encoding", ["mono16", "16UC1", "32FC1"])
def test_raw_image_honours_big_endian(flavour: str, encoding: str) -> None:
    pixels, decode, expected = RAW_CASES[encoding]
    msg = through(flavour, "sensor_msgs/msg/Image", raw_image(encoding, pixels, pad=2, bigendian=True))
    assert_image(decode(msg), expected)


# ---------------------------------------------------------------- sensor_msgs/CompressedImage

SMOOTH_RGB = np.stack(
    [*np.meshgrid(np.linspace(0, 255, 32), np.linspace(40, 200, 24), indexing="xy"), np.full((24, 32), 90.0)],
    axis=2,
).astype(np.uint8)


def _file(image: np.ndarray, fmt: str, **options: Any) -> bytes:
    buffer = io.BytesIO()
    PILImage.fromarray(image).save(buffer, format=fmt, **options)
    return buffer.getvalue()


def compressed(format_string: str, data: bytes) -> dict[str, Any]:
    return {"header": HEADER, "format": format_string, "data": np.frombuffer(data, np.uint8)}


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_jpeg_color_within_codec_tolerance(flavour: str) -> None:
    payload = _file(SMOOTH_RGB, "JPEG", quality=95)
    rgb = decode_color(
        through(flavour, "sensor_msgs/msg/CompressedImage", compressed("bgr8; jpeg compressed bgr8", payload))
    )
    assert rgb.shape == SMOOTH_RGB.shape and rgb.dtype == np.uint8
    error = np.abs(rgb.astype(int) - SMOOTH_RGB.astype(int))
    assert error.mean() < 2.0 and error.max() <= 12


@pytest.mark.parametrize("flavour", FLAVOURS)
@pytest.mark.parametrize(
    ("image", "expected"),
    [(RGB, RGB), (GREY8, np.repeat(GREY8[:, :, None], 3, axis=2))],
    ids=["rgb", "grey"],
)
def test_png_color_is_exact(flavour: str, image: np.ndarray, expected: np.ndarray) -> None:
    msg = through(flavour, "sensor_msgs/msg/CompressedImage", compressed("png", _file(image, "PNG")))
    assert_image(decode_color(msg), expected)


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_plain_16bit_png_depth_is_millimetres(flavour: str) -> None:
    msg = through(flavour, "sensor_msgs/msg/CompressedImage", compressed("16UC1; png", _file(DEPTH_MM, "PNG")))
    assert_image(decode_depth_m(msg), _mm_to_m(DEPTH_MM))


@pytest.mark.parametrize("flavour", FLAVOURS)
@pytest.mark.parametrize("codec", ["png", "rvl"])
def test_compressed_depth_16uc1_round_trips(flavour: str, codec: str) -> None:
    format_string, data = encode_compressed_depth(DEPTH_MM, codec=codec, depth_max_m=20.0)
    assert format_string == f"16UC1; compressedDepth {codec}"
    msg = through(flavour, "sensor_msgs/msg/CompressedImage", compressed(format_string, data))
    assert_image(decode_depth_m(msg), _mm_to_m(DEPTH_MM))


@pytest.mark.parametrize("flavour", ["rosbags-ros1", "mcap-ros2"])
@pytest.mark.parametrize("codec", ["png", "rvl"])
def test_compressed_depth_32fc1_within_quantisation(flavour: str, codec: str) -> None:
    format_string, data = encode_compressed_depth(DEPTH_M, codec=codec, depth_max_m=10.0, depth_quantization=100.0)
    msg = through(flavour, "sensor_msgs/msg/CompressedImage", compressed(format_string, data))
    depth = decode_depth_m(msg)
    expected = _valid_m(DEPTH_M)
    np.testing.assert_array_equal(np.isnan(depth), np.isnan(expected))
    a = struct.unpack("<iff", data[:12])[1]
    step = expected**2 / (a - expected)  # one inverse-depth quantum at that depth
    valid = ~np.isnan(expected)
    assert np.all(np.abs(depth[valid] - expected[valid]) <= 1.01 * step[valid] + 1e-6)


# ---------------------------------------------------------------- motion, sensors, travdata_msgs


def _quaternion(yaw: float) -> dict[str, float]:
    return {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2), "w": math.cos(yaw / 2)}


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_odometry_round_trips(flavour: str) -> None:
    values = {
        "header": HEADER,
        "child_frame_id": "base",
        "pose": {"pose": {"position": {"x": 1.25, "y": -3.5, "z": 0.3}, "orientation": _quaternion(2.0)}},
        "twist": {"twist": {"linear": {"x": 0.75, "y": -0.125, "z": 0.0}, "angular": {"z": -0.5}}},
    }
    msg = through(flavour, "nav_msgs/msg/Odometry", values)
    sample = decoder_for("odometry", msgtype_of(msg))(msg)
    assert sample.stamp_ns == STAMP_NS
    assert (sample.x, sample.y, sample.vx, sample.vy, sample.yaw_rate) == (1.25, -3.5, 0.75, -0.125, -0.5)
    assert sample.yaw == pytest.approx(2.0, abs=1e-12)


@pytest.mark.parametrize("flavour", FLAVOURS)
@pytest.mark.parametrize("stamped", [True, False], ids=["TwistStamped", "Twist"])
def test_command_round_trips(flavour: str, stamped: bool) -> None:
    twist = {"linear": {"x": 0.5, "y": 0.25}, "angular": {"z": 1.5}}
    msgtype = "geometry_msgs/msg/TwistStamped" if stamped else "geometry_msgs/msg/Twist"
    msg = through(flavour, msgtype, {"header": HEADER, "twist": twist} if stamped else twist)
    sample = decoder_for("command", msgtype_of(msg))(msg)
    assert (sample.vx, sample.vy, sample.yaw_rate) == (0.5, 0.25, 1.5)
    assert sample.stamp_ns == (STAMP_NS if stamped else None)


@pytest.mark.parametrize("flavour", FLAVOURS)
@pytest.mark.parametrize(
    ("msgtype", "values"),
    [
        (
            "geometry_msgs/msg/PoseStamped",
            {"pose": {"position": {"x": 4.5, "y": -2.25}, "orientation": {"w": 1.0}}},
        ),
        ("geometry_msgs/msg/PointStamped", {"point": {"x": 4.5, "y": -2.25, "z": 1.0}}),
    ],
    ids=["PoseStamped", "PointStamped"],
)
def test_goal_round_trips(flavour: str, msgtype: str, values: dict[str, Any]) -> None:
    msg = through(flavour, msgtype, {"header": HEADER, **values})
    sample = decoder_for("goal", msgtype_of(msg))(msg)
    assert (sample.stamp_ns, sample.x, sample.y, sample.frame_id) == (STAMP_NS, 4.5, -2.25, "odom")


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_imu_round_trips(flavour: str) -> None:
    values = {
        "header": HEADER,
        "orientation": {"x": 0.1, "y": 0.2, "z": 0.3, "w": 0.9},
        "angular_velocity": {"x": 0.01, "y": -0.02, "z": 0.5},
        "linear_acceleration": {"x": 0.1, "y": 0.0, "z": 9.81},
    }
    msg = through(flavour, "sensor_msgs/msg/Imu", values)
    sample = decoder_for("imu", msgtype_of(msg))(msg)
    assert sample.stamp_ns == STAMP_NS
    np.testing.assert_array_equal(sample.orientation_xyzw, [0.1, 0.2, 0.3, 0.9])
    np.testing.assert_array_equal(sample.angular_velocity, [0.01, -0.02, 0.5])
    np.testing.assert_array_equal(sample.linear_acceleration, [0.1, 0.0, 9.81])


@pytest.mark.parametrize("flavour", FLAVOURS)
@pytest.mark.parametrize("with_effort", [True, False], ids=["effort", "no-effort"])
def test_joint_state_round_trips(flavour: str, with_effort: bool) -> None:
    names = ["FR_hip", "FR_thigh", "FR_calf"]
    values: dict[str, Any] = {
        "header": HEADER,
        "name": names,
        "position": [0.1, 0.8, -1.5],
        "velocity": [0.0, 1.0, -2.0],
    }
    if with_effort:
        values["effort"] = [1.5, -2.5, 3.0]
    msg = through(flavour, "sensor_msgs/msg/JointState", values)
    sample = decoder_for("joints", msgtype_of(msg))(msg)
    assert sample.stamp_ns == STAMP_NS and sample.names == tuple(names)
    np.testing.assert_array_equal(sample.position, [0.1, 0.8, -1.5])
    np.testing.assert_array_equal(sample.velocity, [0.0, 1.0, -2.0])
    np.testing.assert_array_equal(sample.effort, [1.5, -2.5, 3.0] if with_effort else np.zeros(0))


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_locomotion_state_round_trips(flavour: str) -> None:
    values = {
        "header": HEADER,
        "joint_targets": [0.5, -0.25, 1.0, 0.125],
        "gait_phase": 0.75,
        "command": [0.5, 0.0, -1.0],
    }
    msg = through(flavour, "travdata_msgs/msg/LocomotionState", values)
    sample = decoder_for("locomotion_state", msgtype_of(msg))(msg)
    assert sample.stamp_ns == STAMP_NS and sample.gait_phase == 0.75
    np.testing.assert_array_equal(sample.joint_targets, [0.5, -0.25, 1.0, 0.125])
    np.testing.assert_array_equal(sample.command, [0.5, 0.0, -1.0])


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_ground_truth_round_trips(flavour: str) -> None:
    values = {"header": HEADER, "friction": 0.25, "on_pool": True, "collision": False, "goals_reached": 7}
    msg = through(flavour, "travdata_msgs/msg/GroundTruth", values)
    sample = decoder_for("ground_truth", msgtype_of(msg))(msg)
    assert (sample.stamp_ns, sample.friction, sample.on_pool, sample.collision, sample.goals_reached) == (
        STAMP_NS,
        0.25,
        True,
        False,
        7,
    )


@pytest.mark.parametrize("flavour", FLAVOURS)
def test_stamp_of_header_and_of_time(flavour: str) -> None:
    msg = through(flavour, "std_msgs/msg/Header", {"stamp": {"sec": 4_000_000_000 // 2, "nanosec": 999_999_999}})
    assert stamp_ns(msg) == 2_000_000_000_999_999_999
    assert stamp_ns(msg.stamp) == 2_000_000_000_999_999_999
