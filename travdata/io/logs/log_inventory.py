"""What a log holds, for `travdata convert inspect`: topics with counts, rates, sizes, encodings, image formats.

Reading the inventory costs one pass over the log's index (times and sizes) plus the first message of each image
topic (to report its pixel encoding or compression); nothing else is decoded.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from travdata.io.logs.log_types import LogReader
from travdata.io.logs.open_log import LogFiles, open_log

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
"""Message types whose first message is read for its pixel encoding (Image) or format (CompressedImage)."""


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
        record["topics"] = [asdict(t) for t in self.topics]
        return record


def _image_encoding(reader: LogReader, topic: str) -> str | None:
    """The first message's pixel encoding or compression format; None if the topic has no message."""
    for message in reader.messages([topic]):
        decoded = message.decode()
        value = getattr(decoded, "encoding", None) or getattr(decoded, "format", None)
        return str(value) if value is not None else None
    return None


def inventory(log: LogFiles) -> LogInventory:
    """Read what `log` holds (see the module docstring for what this costs)."""
    with open_log(log) as reader:
        topics = reader.topics(with_times=True)
        unreadable = reader.unreadable_topics()
        rows = []
        for info in topics.values():
            encoding = None
            if info.msgtype in IMAGE_TYPES and info.name not in unreadable and info.count:
                encoding = _image_encoding(reader, info.name)
            rows.append(TopicInventory(
                topic=info.name, msgtype=info.msgtype, count=info.count, rate_hz=info.rate_hz,
                first_ns=info.first_ns, last_ns=info.last_ns, total_bytes=info.total_bytes,
                serialization=info.encoding, image_encoding=encoding, unreadable=unreadable.get(info.name),
            ))
        return LogInventory(log=log.name, files=tuple(str(f) for f in log.files), format_name=reader.format_name,
                            topics=tuple(rows))


__all__ = ["IMAGE_TYPES", "LogInventory", "TopicInventory", "inventory"]
