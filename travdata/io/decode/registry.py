"""Message-type names: the type a message carries, and the CameraInfo decoder.

Which decoder reads which message type for which role is the role table's (travdata.io.decode.roles,
`decoder_for`). Both spellings of a type name become one by `normalize_msgtype`, re-exported here from
travdata.io.logs.log_types, where the readers (which do not load the decoders) use it too.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from travdata.errors import UnknownMessageTypeError
from travdata.io.decode.camera_info import decode_camera_info
from travdata.io.logs.log_types import normalize_msgtype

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
