"""Log backend on the mcap library: plain .mcap files with ros1msg or ros2msg schemas.

Records are read with mcap (CRC-checked). Each channel is deserialised by the faster library for its message
size, as measured by bench/readers.py: rosbags' deserialisers for small messages (odometry, IMU, joints),
mcap-ros1/ros2-support's for large ones (images), whose byte arrays are sliced rather than copied.

Channels travdata cannot decode (another encoding such as protobuf or json, no schema, an empty or broken
definition) do not stop the log from opening: `unreadable_topics()` lists them with the reason, and they are
never deserialised.
"""

from __future__ import annotations

import heapq
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import Any, BinaryIO, Literal

from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap_ros1.decoder import DecoderFactory as Ros1DecoderFactory
from mcap_ros2.decoder import DecoderFactory as Ros2DecoderFactory

from travdata.errors import CorruptLogError, TravdataError, UnknownMessageTypeError
from travdata.io.logs.log_types import LogMessage, TopicInfo, normalize_msgtype
from travdata.io.logs.typestores import Definition, RegisteredTypes, register_definitions
from travdata.io.timefmt import format_time_ns

LARGE_MESSAGE_BYTES = 4096
"""Channels whose first message is at least this big are deserialised by mcap-ros*-support, others by rosbags."""

READABLE_ENCODINGS: dict[tuple[str, str], Literal["msg", "idl"]] = {
    ("cdr", "ros2msg"): "msg",
    ("cdr", "ros2idl"): "idl",
    ("ros1", "ros1msg"): "msg",
}
"""(message encoding, schema encoding) pairs travdata deserialises -> the definition format of the schema."""


def mcap_schema_encodings(path: Path) -> set[str]:
    """Schema encodings ('ros1msg', 'ros2msg', ...) used by the channels of one MCAP file."""
    try:
        with path.open("rb") as stream:
            summary = make_reader(stream).get_summary()
    except (McapError, OSError, ValueError, EOFError) as exc:
        raise CorruptLogError(f"{path}: not a readable MCAP file: {exc or type(exc).__name__}") from exc
    if summary is None:
        raise CorruptLogError(f"{path}: MCAP file has no summary section (truncated or still being written?)")
    return {summary.schemas[c.schema_id].encoding for c in summary.channels.values() if c.schema_id in summary.schemas}


class McapLogReader:
    """One log from one or more plain MCAP files (ros1 or cdr messages), merged in log-time order."""

    def __init__(self, paths: Iterable[Path], format_name: str) -> None:
        self.paths = tuple(Path(p) for p in paths)
        self.format_name = format_name
        self._streams: list[BinaryIO] = []
        self._summaries = []
        for path in self.paths:
            try:
                stream = path.open("rb")
                self._streams.append(stream)
                summary = make_reader(stream).get_summary()
            except (McapError, OSError, ValueError, EOFError) as exc:
                self.close()
                raise CorruptLogError(f"{path}: not a readable MCAP file: {exc or type(exc).__name__}") from exc
            if summary is None:
                self.close()
                raise CorruptLogError(f"{path}: MCAP file has no summary section (truncated?)")
            self._summaries.append(summary)
        if not any(summary.channels for summary in self._summaries):
            self.close()
            raise CorruptLogError(f"{self.paths[0]}: MCAP file has no channels (empty log?)")
        self._store: RegisteredTypes | None = None
        self._unreadable: dict[str, str] = {}
        for summary in self._summaries:
            for channel in summary.channels.values():
                why = _encoding_problem(channel, summary.schemas.get(channel.schema_id))
                if why:
                    self._unreadable.setdefault(channel.topic, why)

    def unreadable_topics(self) -> dict[str, str]:
        """Topic -> why it cannot be decoded: another encoding (protobuf, json, ...), no schema, or a schema whose
        definition is empty or does not parse. Reads no message."""
        self._registered()
        return dict(self._unreadable)

    def topics(self, with_times: bool = False) -> dict[str, TopicInfo]:
        """Topic name -> TopicInfo from the files' summary sections (counts, first and last times when indexed)."""
        counts: dict[str, int] = {}
        types: dict[str, str] = {}
        encodings: dict[str, str] = {}
        sizes: dict[str, int] = {}
        first: dict[str, int] = {}
        last: dict[str, int] = {}
        for summary in self._summaries:
            stats_counts = summary.statistics.channel_message_counts if summary.statistics else {}
            per_channel_first: dict[int, int] = {}
            per_channel_last: dict[int, int] = {}
            for index in summary.chunk_indexes:
                for channel_id in index.message_index_offsets:
                    start = index.message_start_time
                    per_channel_first[channel_id] = min(per_channel_first.get(channel_id, start), start)
                    per_channel_last[channel_id] = max(per_channel_last.get(channel_id, 0), index.message_end_time)
            for channel_id, channel in summary.channels.items():
                schema = summary.schemas.get(channel.schema_id)
                types[channel.topic] = normalize_msgtype(schema.name) if schema else "unknown"
                encodings.setdefault(channel.topic, channel.message_encoding)
                counts[channel.topic] = counts.get(channel.topic, 0) + stats_counts.get(channel_id, 0)
                if channel_id in per_channel_first:
                    f = per_channel_first[channel_id]
                    first[channel.topic] = min(first.get(channel.topic, f), f)
                    l_ = per_channel_last[channel_id]
                    last[channel.topic] = max(last.get(channel.topic, l_), l_)
        if with_times:
            first, last, sizes = self._exact_first_last(set(types))
        return {
            n: TopicInfo(n, types[n], counts[n], first.get(n), last.get(n), encodings[n],
                         sizes.get(n, 0) if with_times else None)
            for n in sorted(types)
        }

    def _exact_first_last(self, topics: set[str]) -> tuple[dict[str, int], dict[str, int], dict[str, int]]:
        first: dict[str, int] = {}
        last: dict[str, int] = {}
        sizes: dict[str, int] = {}
        for msg in self.messages(topics, decode=False):
            first.setdefault(msg.topic, msg.log_time_ns)
            last[msg.topic] = msg.log_time_ns
            sizes[msg.topic] = sizes.get(msg.topic, 0) + msg.size_bytes
        return first, last, sizes

    def messages(self, topics: Iterable[str], decode: bool = True) -> Iterator[LogMessage]:
        """Messages on `topics` in log-time order across files.

        With `decode` (the default) a topic in `unreadable_topics()` raises `UnknownMessageTypeError` naming file,
        topic and why; without it, messages carry no decoder (for times and sizes only).
        """
        wanted = list(topics)
        if decode:
            self._registered()
            for topic in sorted(set(wanted) & set(self._unreadable)):
                raise UnknownMessageTypeError(
                    f"{', '.join(str(p) for p in self.paths)}: topic {topic} cannot be decoded: "
                    f"{self._unreadable[topic]}. Map another topic to its role, or record the log with the type's "
                    "package installed (or as ROS1/ROS2 messages)"
                )
        return self._merged(wanted, decode)

    def _merged(self, wanted: list[str], decode: bool) -> Iterator[LogMessage]:
        iterators = [self._file_messages(i, wanted, decode) for i in range(len(self.paths))]
        if len(iterators) == 1:
            yield from iterators[0]
        else:
            yield from heapq.merge(*iterators, key=lambda m: m.log_time_ns)

    def _file_messages(self, index: int, topics: list[str], decode: bool) -> Iterator[LogMessage]:
        path, stream = self.paths[index], self._streams[index]
        stream.seek(0)
        reader = make_reader(stream, validate_crcs=True)
        ros2 = Ros2DecoderFactory()
        ros1 = Ros1DecoderFactory()
        decoders: dict[int, Any] = {}
        registered = self._registered() if decode else None
        last_ok_ns: int | None = None
        iterator = reader.iter_messages(topics=topics, log_time_order=True)
        while True:
            try:
                schema, channel, message = next(iterator)
            except StopIteration:
                return
            except TravdataError:
                raise
            except Exception as exc:  # mcap raises several types on damaged records; keep the cause
                where = f"after {format_time_ns(last_ok_ns)}" if last_ok_ns else "at the start"
                raise CorruptLogError(f"{path}: damaged MCAP data {where}: {exc or type(exc).__name__}") from exc
            last_ok_ns = message.log_time
            decoder = decoders.get(channel.id)
            if decoder is None and registered is not None:
                key = (index, channel.id)
                rosbags_only = key in registered.builtin or (schema is not None and schema.encoding == "ros2idl")
                if (len(message.data) < LARGE_MESSAGE_BYTES or rosbags_only) and schema is not None:
                    decoder = _rosbags_decoder(registered.store, channel.message_encoding, schema)
                if decoder is None and not rosbags_only:
                    decoder = _mcap_decoder(ros2, ros1, channel, schema, path)
                if decoder is None:
                    raise CorruptLogError(
                        f"{path}: topic {channel.topic}: no decoder for message encoding "
                        f"{channel.message_encoding!r} with schema encoding "
                        f"{schema.encoding if schema else None!r}; travdata reads ros1 and cdr (ROS2) messages"
                    )
                decoders[channel.id] = decoder
            yield LogMessage(
                topic=channel.topic,
                msgtype=normalize_msgtype(schema.name) if schema else "unknown",
                log_time_ns=message.log_time,
                source=path,
                size_bytes=len(message.data),
                deserialize=_McapDeserializer(decoder, message.data, path, channel.topic, message.log_time,
                                               schema.name if schema else "unknown"),
            )

    def _registered(self) -> RegisteredTypes:
        """A rosbags typestore with the schema of every decodable channel registered (built once, on first use);
        channels whose definition does not register are added to the unreadable topics."""
        if self._store is None:
            definitions: dict[tuple[int, int], Definition] = {}
            topic_of: dict[tuple[int, int], str] = {}
            ros1 = True
            for index, summary in enumerate(self._summaries):
                for channel in summary.channels.values():
                    schema = summary.schemas.get(channel.schema_id)
                    if channel.topic in self._unreadable or schema is None:
                        continue
                    fmt = READABLE_ENCODINGS[(channel.message_encoding, schema.encoding)]
                    ros1 = ros1 and channel.message_encoding == "ros1"
                    try:
                        text = schema.data.decode()
                    except UnicodeDecodeError:
                        self._unreadable.setdefault(channel.topic, f"the schema of {schema.name} is not UTF-8 text")
                        continue
                    definitions[(index, channel.id)] = Definition(schema.name, fmt, text)
                    topic_of[(index, channel.id)] = channel.topic
            self._store = register_definitions(definitions, ros1)
            for key, why in self._store.unreadable.items():
                self._unreadable.setdefault(topic_of[key], why)
        return self._store

    def close(self) -> None:
        """Close all files."""
        for stream in self._streams:
            stream.close()
        self._streams.clear()

    def __enter__(self) -> McapLogReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _encoding_problem(channel: Any, schema: Any) -> str | None:
    """Why a channel cannot be decoded from its encodings alone, or None."""
    if schema is None:
        return (
            f"the channel stores no schema (message definition); message encoding {channel.message_encoding!r}"
        )
    if (channel.message_encoding, schema.encoding) not in READABLE_ENCODINGS:
        return (
            f"message encoding {channel.message_encoding!r} with schema encoding {schema.encoding!r} "
            f"({schema.name}); travdata decodes ROS1 (ros1/ros1msg) and ROS2 (cdr/ros2msg, cdr/ros2idl) messages"
        )
    return None


def _mcap_decoder(ros2: Ros2DecoderFactory, ros1: Ros1DecoderFactory, channel: Any, schema: Any, path: Path) -> Any:
    """mcap-ros2/ros1-support's decoder for one channel, or None when neither handles it."""
    try:
        return ros2.decoder_for(channel.message_encoding, schema) or ros1.decoder_for(
            channel.message_encoding, schema
        )
    except Exception as exc:  # both libraries raise their own errors on a definition they cannot parse
        raise CorruptLogError(
            f"{path}: topic {channel.topic}: cannot read the message definition of "
            f"{schema.name if schema else 'unknown'}: {exc or type(exc).__name__}"
        ) from exc


def _rosbags_decoder(typestore, encoding: str, schema) -> Any:
    """A rosbags deserialiser for one channel, or None when its type did not register."""
    msgtype = normalize_msgtype(schema.name)
    if msgtype not in typestore.types:
        return None
    if encoding == "cdr":
        return lambda data: typestore.deserialize_cdr(data, msgtype)
    if encoding == "ros1":
        return lambda data: typestore.deserialize_ros1(data, msgtype)
    return None


class _McapDeserializer:
    __slots__ = ("_data", "_decoder", "_msgtype", "_path", "_t_ns", "_topic")

    def __init__(self, decoder, data: bytes, path: Path, topic: str, t_ns: int, msgtype: str) -> None:
        self._decoder, self._data, self._path = decoder, data, path
        self._topic, self._t_ns, self._msgtype = topic, t_ns, msgtype

    def __call__(self) -> object:
        if self._decoder is None:
            raise CorruptLogError(f"{self._path}: topic {self._topic}: message was read without a decoder")
        try:
            return self._decoder(self._data)
        except Exception as exc:  # mcap_ros1/2 raise struct and index errors on short buffers; keep the cause
            raise CorruptLogError(
                f"{self._path}: topic {self._topic} at {format_time_ns(self._t_ns)}: "
                f"cannot deserialise {self._msgtype}: {exc or type(exc).__name__}"
            ) from exc


__all__ = ["READABLE_ENCODINGS", "McapLogReader", "mcap_schema_encodings"]
