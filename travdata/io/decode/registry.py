"""Message-type names: their two spellings, the type a message carries, and the CameraInfo decoder.

Which decoder reads which message type for which role is the role table's (travdata.io.decode.roles,
`decoder_for`); this module holds what that table and the readers share about type names.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from travdata.errors import UnknownMessageTypeError
from travdata.io.decode.camera_info import decode_camera_info

Decoder = Callable[[Any], Any]
"""A decoder: deserialised message -> record (or image array)."""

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


__all__ = [
    "CAMERA_INFO_TYPE",
    "Decoder",
    "camera_info_decoder",
    "msgtype_of",
    "normalize_msgtype",
]
