"""Writing ROS logs in every format travdata reads, through rosbags and mcap; used for samples and tests.

The simulator records through this too, so simulated runs are byte-for-byte the kind of log a robot writes.
Files appear at their final path only once complete (written under a temporary name, then renamed). Latched
topics (`/tf_static`) are marked the way each format records a latched publisher, and key-value metadata goes
where the format has room for it (`add_metadata`).
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Mapping
from functools import cache
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType
from mcap.writer import Writer as McapWriter
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag1 import Writer as Ros1Writer
from rosbags.rosbag2 import StoragePlugin
from rosbags.rosbag2 import Writer as Ros2Writer
from rosbags.rosbag2.metadata import dump_qos_v8  # the YAML ros2 bag stores in an MCAP channel's metadata
from rosbags.typesys.store import Typestore

from travdata.errors import ConfigError
from travdata.io.logs.typestores import default_typestore

LOG_FORMATS = ("mcap", "mcap-ros1", "rosbag2", "rosbag2-mcap", "ros1")
"""mcap: plain ROS2 MCAP (mcap-ros2-support); mcap-ros1: plain MCAP with ros1msg schemas; rosbag2: folder with
sqlite3 storage; rosbag2-mcap: folder with mcap storage; ros1: .bag (optionally compressed)."""

_QOS_INFINITE = QosTime(sec=2147483647, nsec=4294967295)
LATCHED_QOS = Qos(
    history=QosHistory.KEEP_LAST,
    depth=1,
    reliability=QosReliability.RELIABLE,
    durability=QosDurability.TRANSIENT_LOCAL,
    deadline=_QOS_INFINITE,
    lifespan=_QOS_INFINITE,
    liveliness=QosLiveliness.AUTOMATIC,
    liveliness_lease_duration=_QOS_INFINITE,
    avoid_ros_namespace_conventions=False,
)
"""What a ROS2 latched publisher (tf2's StaticTransformBroadcaster) offers: reliable, transient local, depth 1."""


@cache
def writer_typestore(ros1: bool) -> Typestore:
    """The typestore logs are written with: `default_typestore` (which includes the standard types rosbags' ROS1
    Noetic store lacks, such as tf2_msgs/TFMessage)."""
    return default_typestore(ros1)


class LogWriter:
    """Writes rosbags message objects to one log; `typestore` builds messages of the right ROS version."""

    def __init__(self, path: Path, fmt: str, compression: str | None = None) -> None:
        if fmt not in LOG_FORMATS:
            raise ConfigError(f"unknown log format {fmt!r}; choose one of {', '.join(LOG_FORMATS)}")
        self.path = Path(path)
        self.fmt = fmt
        self.ros1 = fmt in ("ros1", "mcap-ros1")
        self.typestore = writer_typestore(self.ros1)
        self._tmp = self.path.with_name(f".{self.path.name}.partial")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        _remove(self._tmp)
        self._connections: dict[str, Any] = {}
        self._seq = 0
        if fmt == "ros1":
            self._writer = Ros1Writer(self._tmp)
            if compression:
                self._writer.set_compression(Ros1Writer.CompressionFormat[compression.upper()])
            self._writer.open()
        elif fmt in ("rosbag2", "rosbag2-mcap"):
            plugin = StoragePlugin.MCAP if fmt == "rosbag2-mcap" else StoragePlugin.SQLITE3
            self._writer = Ros2Writer(self._tmp, version=9, storage_plugin=plugin)
            self._writer.open()
        else:
            self._stream = self._tmp.open("wb")
            self._writer = McapWriter(self._stream, compression=CompressionType.ZSTD)
            self._writer.start(profile="ros1" if self.ros1 else "ros2", library="travdata")
            self._schemas: dict[str, int] = {}

    def header(self, stamp_ns: int, frame_id: str) -> Any:
        """A std_msgs/Header for this log's ROS version."""
        types = self.typestore.types
        stamp = types["builtin_interfaces/msg/Time"](sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000)
        if self.ros1:
            self._seq += 1
            return types["std_msgs/msg/Header"](seq=self._seq, stamp=stamp, frame_id=frame_id)
        return types["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)

    def msg(self, msgtype: str, **fields: Any) -> Any:
        """Build a message object of `msgtype` ('pkg/msg/Type') from its fields."""
        return self.typestore.types[msgtype](**fields)

    @property
    def supports_metadata(self) -> bool:
        """Whether `add_metadata` stores anything: MCAP files and rosbag2 folders do, ROS1 bags have no place."""
        return self.fmt != "ros1"

    def add_metadata(self, name: str, data: Mapping[str, str]) -> bool:
        """Store string key-value metadata under `name` inside the log; False (nothing stored) for a ROS1 bag.

        Plain MCAP files (mcap, mcap-ros1) get one MCAP Metadata record `name`. rosbag2 folders (either
        storage) get one `custom_data` entry per key in metadata.yaml, named `name/key` (rosbag2 has no named
        records; rosbags and ros2 bag info read custom_data). ROS1 bags hold only connections and messages.
        """
        items = dict(data)
        for key, value in items.items():
            if not isinstance(key, str) or not isinstance(value, str):
                raise ConfigError(f"{self.path}: metadata {name!r} must map strings to strings, got {key!r}")
        if self.fmt == "ros1":
            return False
        if self.fmt in ("rosbag2", "rosbag2-mcap"):
            for key, value in items.items():
                self._writer.set_custom_data(f"{name}/{key}", value)
            return True
        self._writer.add_metadata(name, items)
        return True

    def write(self, topic: str, msgtype: str, log_time_ns: int, message: Any, *, latched: bool = False) -> None:
        """Append one message; topics are registered on first use.

        `latched` (read when the topic is first written) marks a latched publisher, as `/tf_static` is: a ROS1
        connection with `latching=1`, a rosbag2 connection or ROS2 MCAP channel offering transient-local QoS
        (`offered_qos_profiles`, as ros2 bag records it), an MCAP ROS1 channel with `latching: "1"` metadata.
        Write a latched topic's message first so players see it from the start.
        """
        if self.fmt in ("ros1", "rosbag2", "rosbag2-mcap"):
            conn = self._connections.get(topic)
            if conn is None:
                if self.fmt == "ros1":
                    conn = self._writer.add_connection(
                        topic, msgtype, typestore=self.typestore, latching=1 if latched else None
                    )
                else:
                    conn = self._writer.add_connection(
                        topic, msgtype, typestore=self.typestore, offered_qos_profiles=[LATCHED_QOS] if latched else ()
                    )
                self._connections[topic] = conn
            data = (
                self.typestore.serialize_ros1(message, msgtype)
                if self.ros1
                else self.typestore.serialize_cdr(message, msgtype)
            )
            self._writer.write(conn, log_time_ns, data)
            return
        channel = self._connections.get(topic)
        if channel is None:
            schema_id = self._schemas.get(msgtype)
            if schema_id is None:
                text, _digest = self.typestore.generate_msgdef(msgtype, ros_version=1 if self.ros1 else 2)
                name = msgtype.replace("/msg/", "/") if self.ros1 else msgtype
                schema_id = self._writer.register_schema(
                    name=name, encoding="ros1msg" if self.ros1 else "ros2msg", data=text.encode()
                )
                self._schemas[msgtype] = schema_id
            metadata: dict[str, str] = {}
            if latched:
                metadata = {"latching": "1"} if self.ros1 else {"offered_qos_profiles": dump_qos_v8([LATCHED_QOS])}
            channel = self._writer.register_channel(
                topic=topic, message_encoding="ros1" if self.ros1 else "cdr", schema_id=schema_id, metadata=metadata
            )
            self._connections[topic] = channel
        data = (
            self.typestore.serialize_ros1(message, msgtype)
            if self.ros1
            else self.typestore.serialize_cdr(message, msgtype)
        )
        self._writer.add_message(channel_id=channel, log_time=log_time_ns, publish_time=log_time_ns, data=data)

    def close(self) -> Path:
        """Finish the file and move it to its final path; returns that path."""
        if self.fmt in ("ros1", "rosbag2", "rosbag2-mcap"):
            self._writer.close()
        else:
            self._writer.finish()
            self._stream.close()
        _remove(self.path)
        os.replace(self._tmp, self.path)
        if self.fmt in ("rosbag2", "rosbag2-mcap"):
            _rename_storage_files(self.path, self._tmp.name)
        return self.path

    def abort(self) -> None:
        """Drop the partial file after a failure."""
        try:
            if self.fmt not in ("ros1", "rosbag2", "rosbag2-mcap"):
                self._stream.close()
        finally:
            _remove(self._tmp)

    def __enter__(self) -> LogWriter:
        return self

    def __exit__(self, exc_type: object, *rest: object) -> None:
        if exc_type is None:
            self.close()
        else:
            self.abort()


def _rename_storage_files(folder: Path, old_stem: str) -> None:
    """rosbag2 names its storage files after the folder; fix them and metadata.yaml after the rename."""
    metadata = folder / "metadata.yaml"
    text = metadata.read_text()
    for f in folder.iterdir():
        if f.name.startswith(old_stem):
            new_name = folder.name + f.name[len(old_stem):]
            f.rename(folder / new_name)
            text = text.replace(f.name, new_name)
    metadata.write_text(text)


def _remove(path: Path) -> None:
    if path.is_dir():
        shutil.rmtree(path)
    elif path.exists():
        path.unlink()


__all__ = ["LATCHED_QOS", "LOG_FORMATS", "LogWriter", "writer_typestore"]
