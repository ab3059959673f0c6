"""What a log holds, for `travdata convert inspect`: topics with counts, rates, sizes, encodings, image formats
and the cameras' calibrations.

Reading the inventory costs one pass over the log's index (times and sizes) plus the first message of each image
topic (its pixel encoding or compression and, for raw images, its size) and of each CameraInfo topic (the
intrinsics a mapping's `info` would store); nothing else is decoded.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from travdata.io.decode.camera_info import decode_camera_info
from travdata.io.decode.errors import DecodeError
from travdata.io.logs.log_types import LogReader
from travdata.io.logs.open_log import LogFiles, open_log

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
"""Message types whose first message is read for its pixel encoding (Image) or format (CompressedImage)."""
CAMERA_INFO_TYPE = "sensor_msgs/msg/CameraInfo"
"""The calibration topic type whose first message is read for the camera's intrinsics."""


@dataclass(frozen=True)
class CameraCalibration:
    """A CameraInfo topic's first message, as far as choosing and checking a mapping's camera needs it."""

    frame_id: str
    width: int
    height: int
    distortion_model: str
    fx: float
    fy: float
    cx: float
    cy: float
    """Focal lengths and principal point in pixels (K's diagonal and last column)."""


@dataclass(frozen=True)
class TopicInventory:
    """One topic of a log as `convert inspect` reports it."""

    topic: str
    msgtype: str
    count: int
    rate_hz: float | None
    first_ns: int | None
    """Log time of the first message, nanoseconds since the Unix epoch (None when the index does not say)."""
    last_ns: int | None
    total_bytes: int | None
    """Serialised size of all messages on the topic."""
    serialization: str | None
    """How the log serialises the topic: 'cdr', 'ros1', 'protobuf', ..."""
    image_encoding: str | None
    """Image topics: the first message's `encoding` (rgb8, 16UC1, ...) or `format` (jpeg, '16UC1; compressedDepth
    png', ...); None for other topics."""
    image_size: tuple[int, int] | None
    """Raw Image topics: the first message's (width, height) in pixels; None otherwise (a compressed image's size
    is known only after decoding it)."""
    calibration: CameraCalibration | None
    """CameraInfo topics: the first message's calibration; None for other topics or when it does not parse."""
    unreadable: str | None
    """Why travdata cannot decode this topic (it is then skipped unless mapped), None when it can."""


@dataclass(frozen=True)
class LogInventory:
    """Every topic of one log."""

    log: str
    files: tuple[str, ...]
    format_name: str
    topics: tuple[TopicInventory, ...]

    def to_json(self) -> dict[str, Any]:
        """A JSON-ready dict (what `convert inspect --json` prints, one per log)."""
        record = asdict(self)
        record["files"] = list(self.files)
        record["topics"] = [{**asdict(t), "image_size": None if t.image_size is None else list(t.image_size)}
                            for t in self.topics]
        return record


def _first_message(reader: LogReader, topic: str) -> Any | None:
    """The topic's first message, decoded; None if the topic has none."""
    for message in reader.messages([topic]):
        return message.decode()
    return None


def _image_encoding(msg: Any) -> str | None:
    """An image message's pixel encoding (Image) or compression format (CompressedImage)."""
    value = getattr(msg, "encoding", None) or getattr(msg, "format", None)
    return str(value) if value is not None else None


def _image_size(msg: Any) -> tuple[int, int] | None:
    """A raw Image's (width, height); None for a CompressedImage, which carries no size."""
    width, height = getattr(msg, "width", None), getattr(msg, "height", None)
    return None if width is None or height is None else (int(width), int(height))


def _calibration(msg: Any) -> CameraCalibration | None:
    """The calibration of a CameraInfo message, read by the decoder `convert logs` uses (ROS1 `K` or ROS2 `k`);
    None where that decoder refuses it (K or P malformed, size not positive), since an inventory reports a broken
    calibration by its absence and `convert logs` names what is wrong with it."""
    try:
        info = decode_camera_info(msg)
    except DecodeError:
        return None
    return CameraCalibration(
        frame_id=info.frame_id, width=info.width, height=info.height, distortion_model=info.distortion_model,
        fx=info.K[0], fy=info.K[4], cx=info.K[2], cy=info.K[5],
    )


def inventory(log: LogFiles) -> LogInventory:
    """Read what `log` holds (see the module docstring for what this costs)."""
    with open_log(log) as reader:
        topics = reader.topics(with_times=True)
        unreadable = reader.unreadable_topics()
        rows = []
        for info in topics.values():
            encoding = size = calibration = None
            readable = info.name not in unreadable and info.count
            if readable and info.msgtype in IMAGE_TYPES:
                first = _first_message(reader, info.name)
                if first is not None:
                    encoding, size = _image_encoding(first), _image_size(first)
            elif readable and info.msgtype == CAMERA_INFO_TYPE:
                first = _first_message(reader, info.name)
                calibration = None if first is None else _calibration(first)
            rows.append(TopicInventory(
                topic=info.name, msgtype=info.msgtype, count=info.count, rate_hz=info.rate_hz,
                first_ns=info.first_ns, last_ns=info.last_ns, total_bytes=info.total_bytes,
                serialization=info.encoding, image_encoding=encoding, image_size=size, calibration=calibration,
                unreadable=unreadable.get(info.name),
            ))
        return LogInventory(log=log.name, files=tuple(str(f) for f in log.files), format_name=reader.format_name,
                            topics=tuple(rows))


__all__ = ["CAMERA_INFO_TYPE", "IMAGE_TYPES", "CameraCalibration", "LogInventory", "TopicInventory", "inventory"]
