"""The (role, message type) -> decoder registry: both type spellings, and the errors for misses."""

from __future__ import annotations

import pytest

from travdata.errors import ConfigError, UnknownMessageTypeError
from travdata.io.decode import (
    CAMERA_INFO_TYPE,
    ROLES,
    camera_info_decoder,
    decode_camera_info,
    decode_color,
    decode_depth_m,
    decode_ground_truth,
    decode_imu,
    decode_joint_state,
    decode_joint_state_action,
    decode_locomotion_state,
    decode_multi_array_action,
    decode_odometry,
    decode_point_goal,
    decode_pose_goal,
    decode_twist,
    decode_twist_stamped,
    decoder_for,
    normalize_msgtype,
    supported_types,
)

EXPECTED = [
    ("last_action", "std_msgs/msg/Float32MultiArray", decode_multi_array_action),
    ("last_action", "std_msgs/msg/Float64MultiArray", decode_multi_array_action),
    ("last_action", "sensor_msgs/msg/JointState", decode_joint_state_action),
    ("color", "sensor_msgs/msg/Image", decode_color),
    ("color", "sensor_msgs/msg/CompressedImage", decode_color),
    ("depth", "sensor_msgs/msg/Image", decode_depth_m),
    ("depth", "sensor_msgs/msg/CompressedImage", decode_depth_m),
    ("odometry", "nav_msgs/msg/Odometry", decode_odometry),
    ("command", "geometry_msgs/msg/Twist", decode_twist),
    ("command", "geometry_msgs/msg/TwistStamped", decode_twist_stamped),
    ("goal", "geometry_msgs/msg/PoseStamped", decode_pose_goal),
    ("goal", "geometry_msgs/msg/PointStamped", decode_point_goal),
    ("imu", "sensor_msgs/msg/Imu", decode_imu),
    ("joints", "sensor_msgs/msg/JointState", decode_joint_state),
    ("locomotion_state", "travdata_msgs/msg/LocomotionState", decode_locomotion_state),
    ("ground_truth", "travdata_msgs/msg/GroundTruth", decode_ground_truth),
]


@pytest.mark.parametrize("ros1_spelling", [False, True], ids=["pkg/msg/Type", "pkg/Type"])
@pytest.mark.parametrize(("role", "msgtype", "decoder"), EXPECTED, ids=[f"{r}-{t}" for r, t, _ in EXPECTED])
def test_decoder_for(role: str, msgtype: str, decoder: object, ros1_spelling: bool) -> None:
    name = msgtype.replace("/msg/", "/") if ros1_spelling else msgtype
    assert decoder_for(role, name) is decoder


def test_every_role_is_covered() -> None:
    assert set(ROLES) == {role for role, _, _ in EXPECTED}
    for role in ROLES:
        assert set(supported_types(role)) == {t for r, t, _ in EXPECTED if r == role}


def test_unknown_type_names_role_type_and_supported() -> None:
    with pytest.raises(UnknownMessageTypeError) as info:
        decoder_for("odometry", "geometry_msgs/PoseWithCovarianceStamped")
    text = str(info.value)
    assert "'geometry_msgs/PoseWithCovarianceStamped'" in text
    assert "'odometry'" in text and "nav_msgs/msg/Odometry" in text


def test_type_of_other_role_is_unknown() -> None:
    with pytest.raises(UnknownMessageTypeError, match=r"'command' supports: geometry_msgs/msg/Twist"):
        decoder_for("command", "nav_msgs/msg/Odometry")


def test_unknown_role_raises_config_error() -> None:
    with pytest.raises(ConfigError, match=r"unknown topic role 'lidar'; known roles: color, depth"):
        decoder_for("lidar", "sensor_msgs/msg/PointCloud2")


@pytest.mark.parametrize("name", [CAMERA_INFO_TYPE, "sensor_msgs/CameraInfo"])
def test_camera_info_decoder_takes_both_spellings(name: str) -> None:
    assert camera_info_decoder(name) is decode_camera_info


def test_camera_info_is_no_role_and_another_type_is_refused() -> None:
    assert "camera_info" not in ROLES
    with pytest.raises(UnknownMessageTypeError, match=r"must carry sensor_msgs/msg/CameraInfo, not 'sensor_msgs/Im"):
        camera_info_decoder("sensor_msgs/Image")


@pytest.mark.parametrize(
    ("name", "expected"),
    [("sensor_msgs/Image", "sensor_msgs/msg/Image"), ("sensor_msgs/msg/Image", "sensor_msgs/msg/Image")],
)
def test_normalize_msgtype(name: str, expected: str) -> None:
    assert normalize_msgtype(name) == expected
