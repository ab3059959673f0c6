"""Records and the reader protocol shared by every log backend (ROS1 bag, rosbag2, plain MCAP)."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple, Protocol


@dataclass(frozen=True)
class TopicInfo:
    """What a log holds on one topic."""

    name: str
    msgtype: str
    """ROS2 spelling, e.g. 'sensor_msgs/msg/Image'."""
    count: int
    first_ns: int | None = None
    """Log time of the first message, None when the backend's index does not say."""
    last_ns: int | None = None
    encoding: str | None = None
    """How messages are serialised as the log says: 'cdr', 'ros1', or another (e.g. 'protobuf', 'json'); None
    when the backend does not say. Topics travdata cannot decode are in `LogReader.unreadable_topics()`."""
    total_bytes: int | None = None
    """Sum of the serialised message sizes, filled by `topics(with_times=True)` (the same pass), else None."""

    @property
    def rate_hz(self) -> float | None:
        """Mean message rate from count and span, None when unknown."""
        if self.first_ns is None or self.last_ns is None or self.count < 2 or self.last_ns <= self.first_ns:
            return None
        return (self.count - 1) / ((self.last_ns - self.first_ns) * 1e-9)


class LogMessage(NamedTuple):
    """One message in log-time order; `decode()` deserialises it on demand (cheap to skip).

    A NamedTuple rather than a frozen dataclass: one is built per message, and this is measurably cheaper.
    """

    topic: str
    msgtype: str
    log_time_ns: int
    source: Path
    """The file the message came from, for error messages."""
    size_bytes: int
    deserialize: Callable[[], Any]

    def decode(self) -> Any:
        """The deserialised ROS message object (attribute access, ROS field names)."""
        return self.deserialize()


class LogReader(Protocol):
    """A log made of one or more files, read as one stream in log-time order."""

    paths: tuple[Path, ...]
    format_name: str
    """Human-readable backend, e.g. 'ROS1 bag', 'rosbag2 (sqlite3)', 'MCAP (ros1msg)'."""

    def topics(self, with_times: bool = False) -> dict[str, TopicInfo]:
        """Topic name -> TopicInfo for every topic; `with_times` fills first/last times (may cost a pass)."""
        ...

    def unreadable_topics(self) -> dict[str, str]:
        """Topic -> why its messages cannot be decoded, in plain text, for every such topic.

        Unknown or unsupported encodings (protobuf, json, ...), a missing, empty or broken message definition.
        These topics are still listed by `topics()`; `messages()` refuses them. Cheap: no message is read.
        """
        ...

    def messages(self, topics: Iterable[str]) -> Iterator[LogMessage]:
        """Messages on `topics` in log-time order across all files.

        Raises `UnknownMessageTypeError` naming file, topic and why when a topic is in `unreadable_topics()`.
        """
        ...

    def close(self) -> None:
        """Release file handles."""
        ...

    def __enter__(self) -> LogReader: ...

    def __exit__(self, *exc: object) -> None: ...


def normalize_msgtype(msgtype: str) -> str:
    """Return a message type in ROS2 spelling: "sensor_msgs/Image" -> "sensor_msgs/msg/Image".

    ROS1 bags and ros1msg MCAP schemas name types "pkg/Type"; ROS2 and rosbags use "pkg/msg/Type". Surrounding
    whitespace and slashes are dropped. The one normaliser of type names: the readers name topics' types with it
    and the role table (travdata.io.decode) looks decoders up with it; it lives here, not in decode, so a reader
    does not load the decoders.
    """
    parts = msgtype.strip().strip("/").split("/")
    if len(parts) == 2:
        return f"{parts[0]}/msg/{parts[1]}"
    return "/".join(parts)


__all__ = ["LogMessage", "LogReader", "TopicInfo", "normalize_msgtype"]
