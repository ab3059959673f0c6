"""Which decoder turns which message type into what: the (role, message type) -> decoder table.

A role is what a topic means to the dataset ("color", "odometry", ...); the message type is what the
log says the topic carries. The reader asks `decoder_for(role, msgtype)` once per topic and then calls
the decoder on every message, so an unsupported pairing fails before any message is read.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from travdata.errors import ConfigError, UnknownMessageTypeError
from travdata.io.decode.actions import decode_joint_state_action, decode_multi_array_action
from travdata.io.decode.camera_info import decode_camera_info
from travdata.io.decode.images import decode_color, decode_depth_m
from travdata.io.decode.motion import (
    decode_odometry,
    decode_point_goal,
    decode_pose_goal,
    decode_twist,
    decode_twist_stamped,
)
from travdata.io.decode.sensors import (
    decode_ground_truth,
    decode_imu,
    decode_joint_state,
    decode_locomotion_state,
)

Decoder = Callable[[Any], Any]

_IMAGE = "sensor_msgs/msg/Image"
_COMPRESSED = "sensor_msgs/msg/CompressedImage"

DECODERS: dict[str, dict[str, Decoder]] = {
    "color": {_IMAGE: decode_color, _COMPRESSED: decode_color},
    "depth": {_IMAGE: decode_depth_m, _COMPRESSED: decode_depth_m},
    "odometry": {"nav_msgs/msg/Odometry": decode_odometry},
    "command": {
        "geometry_msgs/msg/Twist": decode_twist,
        "geometry_msgs/msg/TwistStamped": decode_twist_stamped,
    },
    "goal": {
        "geometry_msgs/msg/PoseStamped": decode_pose_goal,
        "geometry_msgs/msg/PointStamped": decode_point_goal,
    },
    "imu": {"sensor_msgs/msg/Imu": decode_imu},
    "joints": {"sensor_msgs/msg/JointState": decode_joint_state},
    "locomotion_state": {"travdata_msgs/msg/LocomotionState": decode_locomotion_state},
    "ground_truth": {"travdata_msgs/msg/GroundTruth": decode_ground_truth},
    "last_action": {
        "std_msgs/msg/Float32MultiArray": decode_multi_array_action,
        "std_msgs/msg/Float64MultiArray": decode_multi_array_action,
        "sensor_msgs/msg/JointState": decode_joint_state_action,
    },
}
"""role -> {message type in "pkg/msg/Type" spelling -> decoder}."""

ROLES: tuple[str, ...] = tuple(DECODERS)
"""Every role a topic mapping may assign."""


CAMERA_INFO_TYPE = "sensor_msgs/msg/CameraInfo"
"""The message type of a camera's `info` topic (not a role: it feeds the metadata of a camera's feature)."""


def camera_info_decoder(msgtype: str) -> Decoder:
    """The CameraInfo decoder for a camera's info topic of type `msgtype` (either spelling);
    UnknownMessageTypeError naming the type when it is not sensor_msgs/CameraInfo."""
    if normalize_msgtype(msgtype) != CAMERA_INFO_TYPE:
        raise UnknownMessageTypeError(
            f"a camera's info topic must carry {CAMERA_INFO_TYPE}, not {msgtype!r}; map the camera's "
            "sensor_msgs/CameraInfo topic as its info, or leave info out"
        )
    return decode_camera_info


def normalize_msgtype(msgtype: str) -> str:
    """Return a message type in ROS2 spelling: "sensor_msgs/Image" -> "sensor_msgs/msg/Image".

    ROS1 bags and ros1msg MCAP schemas name types "pkg/Type"; ROS2 and rosbags use "pkg/msg/Type".
    """
    parts = msgtype.strip().split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    return "/".join(parts)


def msgtype_of(msg: Any) -> str | None:
    """Return the type name a deserialised message carries (rosbags `__msgtype__`, mcap `_type`), ROS2
    spelling, or None when it carries none."""
    name = getattr(msg, "__msgtype__", None) or getattr(msg, "_type", None)
    return normalize_msgtype(name) if isinstance(name, str) else None


def supported_types(role: str) -> tuple[str, ...]:
    """Return the message types (ROS2 spelling) that can fill a role."""
    return tuple(_role_table(role))


def _role_table(role: str) -> dict[str, Decoder]:
    try:
        return DECODERS[role]
    except KeyError:
        raise ConfigError(f"unknown topic role {role!r}; known roles: {', '.join(ROLES)}") from None


def decoder_for(role: str, msgtype: str) -> Decoder:
    """Return the function that decodes messages of `msgtype` for `role`.

    `msgtype` may be spelled "pkg/msg/Type" or "pkg/Type". Raises `UnknownMessageTypeError` naming the
    role, the type and the types the role supports; `ConfigError` for an unknown role.
    """
    table = _role_table(role)
    try:
        return table[normalize_msgtype(msgtype)]
    except KeyError:
        raise UnknownMessageTypeError(
            f"no decoder for message type {msgtype!r} in role {role!r}; "
            f"{role!r} supports: {', '.join(table)}. Map the topic to a role its type fits, "
            "or convert it to a supported type before recording"
        ) from None


__all__ = [
    "CAMERA_INFO_TYPE",
    "DECODERS",
    "ROLES",
    "Decoder",
    "camera_info_decoder",
    "decoder_for",
    "msgtype_of",
    "normalize_msgtype",
    "supported_types",
]
