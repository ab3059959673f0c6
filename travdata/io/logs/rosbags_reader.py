"""Log backend on rosbags: ROS1 bags (plain or compressed) and rosbag2 folders (sqlite3 or mcap storage).

Records are read with rosbags' bag readers; the typestore is built per connection (travdata.io.logs.typestores), so
a connection whose definition is missing, empty or broken is reported by `unreadable_topics()` instead of
refusing the log. rosbag2's sqlite3 storage is read by `_Sqlite3Storage` below rather than rosbags' own, which
fails the whole log on the empty definition rosbag2 stores when a custom type was missing at record time.
"""

from __future__ import annotations

import heapq
import sqlite3
from collections.abc import Collection, Iterable, Iterator, Mapping
from pathlib import Path
from typing import Any, ClassVar

from rosbags.interfaces import (
    Connection,
    ConnectionExtRosbag2,
    MessageDefinition,
    MessageDefinitionFormat,
)
from rosbags.rosbag1 import Reader as Ros1Reader
from rosbags.rosbag1 import ReaderError as Ros1ReaderError
from rosbags.rosbag2 import Reader as Ros2Reader
from rosbags.rosbag2 import ReaderError as Ros2ReaderError
from rosbags.rosbag2.metadata import ReaderMetadata, parse_qos
from rosbags.rosbag2.reader import DirectoryReader
from rosbags.rosbag2.storage_mcap import McapReader as Rosbag2McapStorage

from travdata.errors import CorruptLogError, TravdataError, UnknownMessageTypeError
from travdata.io.logs.log_types import LogMessage, TopicInfo, normalize_msgtype
from travdata.io.logs.typestores import Definition, register_definitions
from travdata.io.timefmt import format_time_ns

_DEFINITION_FORMATS = {
    MessageDefinitionFormat.MSG: "msg",
    MessageDefinitionFormat.IDL: "idl",
    MessageDefinitionFormat.NONE: "none",
}


class RosbagsLogReader:
    """One log from ROS1 bag files, or from one or more rosbag2 folders / storage files, in log-time order."""

    def __init__(self, paths: Iterable[Path], format_name: str) -> None:
        self.paths = tuple(Path(p) for p in paths)
        self.format_name = format_name
        self._ros1 = all(p.suffix == ".bag" for p in self.paths)
        self._readers: list[Any] = []
        try:
            for path in self.paths:
                reader = Ros1Reader(path) if self._ros1 else _Rosbag2Reader(path)
                reader.open()
                self._readers.append(reader)
        except (Ros1ReaderError, Ros2ReaderError, OSError, ValueError, KeyError, IndexError) as exc:
            self.close()
            # rosbags raises a bare KeyError on a value it has no entry for (e.g. a protobuf schema in mcap storage)
            why = f"unsupported value {exc} in the log's records" if isinstance(exc, KeyError) else str(exc)
            raise CorruptLogError(
                f"cannot open {self._describe()} as {format_name}: {why or type(exc).__name__}. "
                "Is the file complete (not truncated) and of this format?"
            ) from exc
        self._connections: list[tuple[int, Connection]] = [
            (index, conn) for index, reader in enumerate(self._readers) for conn in reader.connections
        ]
        definitions = {
            key: Definition(conn.msgtype, _DEFINITION_FORMATS[conn.msgdef.format], conn.msgdef.data, conn.digest)
            for key, (_index, conn) in enumerate(self._connections)
        }
        registered = register_definitions(definitions, self._ros1)
        self._typestore = registered.store
        self._unreadable: dict[str, str] = {}
        for key, (_index, conn) in enumerate(self._connections):
            why = registered.unreadable.get(key) or self._encoding_problem(conn)
            if why:
                self._unreadable.setdefault(conn.topic, why)

    def _describe(self) -> str:
        return ", ".join(str(p) for p in self.paths)

    def _encoding_problem(self, conn: Connection) -> str | None:
        if isinstance(conn.ext, ConnectionExtRosbag2) and conn.ext.serialization_format != "cdr":
            return f"serialization format {conn.ext.serialization_format!r} (travdata decodes cdr)"
        return None

    def _encoding(self, conn: Connection) -> str:
        return conn.ext.serialization_format if isinstance(conn.ext, ConnectionExtRosbag2) else "ros1"

    def topics(self, with_times: bool = False) -> dict[str, TopicInfo]:
        """Topic name -> TopicInfo; `with_times` adds first/last times and byte totals at the cost of one raw pass."""
        counts: dict[str, int] = {}
        types: dict[str, str] = {}
        encodings: dict[str, str] = {}
        for _index, conn in self._connections:
            counts[conn.topic] = counts.get(conn.topic, 0) + conn.msgcount
            types[conn.topic] = normalize_msgtype(conn.msgtype)
            encodings.setdefault(conn.topic, self._encoding(conn))
        first, last, sizes = self._first_last_times() if with_times else ({}, {}, {})
        return {
            name: TopicInfo(name, types[name], counts[name], first.get(name), last.get(name), encodings[name],
                            sizes.get(name, 0) if with_times else None)
            for name in sorted(counts)
        }

    def unreadable_topics(self) -> dict[str, str]:
        """Topic -> why its messages cannot be decoded (missing, empty or broken definition, not cdr)."""
        return dict(self._unreadable)

    def _first_last_times(self) -> tuple[dict[str, int], dict[str, int], dict[str, int]]:
        first: dict[str, int] = {}
        last: dict[str, int] = {}
        sizes: dict[str, int] = {}
        try:
            for _index, conn, t_ns, raw in self._raw([c for _i, c in self._connections]):
                first.setdefault(conn.topic, t_ns)
                last[conn.topic] = t_ns
                sizes[conn.topic] = sizes.get(conn.topic, 0) + len(raw)
        except TravdataError:
            raise
        except Exception as exc:  # rosbags raises many types on damaged chunks; add context, keep the cause
            raise CorruptLogError(f"{self._describe()}: damaged data while indexing: {exc}") from exc
        return first, last, sizes

    def _raw(self, conns: Collection[Connection]) -> Iterator[tuple[int, Connection, int, bytes]]:
        """(reader index, connection, log time, raw bytes) for `conns`, merged across files in time order."""
        wanted = {id(c) for c in conns}
        streams = []
        for index, reader in enumerate(self._readers):
            mine = [c for c in reader.connections if id(c) in wanted]
            if mine:
                streams.append(((index, conn, t_ns, raw) for conn, t_ns, raw in reader.messages(connections=mine)))
        if len(streams) == 1:
            return streams[0]
        return heapq.merge(*streams, key=lambda item: item[2])

    def messages(self, topics: Iterable[str]) -> Iterator[LogMessage]:
        """Messages on `topics` in log-time order; decode() deserialises with the log's own definitions.

        Raises `UnknownMessageTypeError` (naming file, topic and why) when a topic is in `unreadable_topics()`.
        """
        wanted = set(topics)
        for topic in sorted(wanted & set(self._unreadable)):
            raise UnknownMessageTypeError(
                f"{self._describe()}: topic {topic} cannot be decoded: {self._unreadable[topic]}. "
                "Map another topic to its role, or record the log with the type's package installed"
            )
        return self._messages([c for _i, c in self._connections if c.topic in wanted])

    def _messages(self, conns: list[Connection]) -> Iterator[LogMessage]:
        if not conns:
            return
        store = self._typestore
        deserialize = store.deserialize_ros1 if self._ros1 else store.deserialize_cdr
        last_ok_ns: int | None = None
        last_topic = "?"
        iterator = self._raw(conns)
        while True:
            try:
                item = next(iterator)
            except StopIteration:
                return
            except TravdataError:
                raise
            except Exception as exc:  # damaged chunk or truncated file mid-stream; add context, keep the cause
                where = f"after {last_topic} at {format_time_ns(last_ok_ns)}" if last_ok_ns else "at the start"
                raise CorruptLogError(f"{self._describe()}: damaged data {where}: {exc}") from exc
            index, conn, t_ns, raw = item
            last_ok_ns, last_topic = t_ns, conn.topic
            source = self.paths[index]
            yield LogMessage(
                topic=conn.topic,
                msgtype=normalize_msgtype(conn.msgtype),
                log_time_ns=t_ns,
                source=source,
                size_bytes=len(raw),
                deserialize=_Deserializer(deserialize, raw, conn.msgtype, source, conn.topic, t_ns),
            )

    def close(self) -> None:
        """Close all files."""
        readers, self._readers = self._readers, []
        for reader in readers:
            reader.close()

    def __enter__(self) -> RosbagsLogReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _Deserializer:
    """Deferred deserialisation of one raw message, turning failures into CorruptLogError with context."""

    __slots__ = ("_func", "_msgtype", "_raw", "_source", "_t_ns", "_topic")

    def __init__(self, func, raw: bytes, msgtype: str, source: Path, topic: str, t_ns: int) -> None:
        self._func, self._raw, self._msgtype = func, raw, msgtype
        self._source, self._topic, self._t_ns = source, topic, t_ns

    def __call__(self) -> object:
        try:
            return self._func(self._raw, self._msgtype)
        except Exception as exc:  # rosbags SerdeError, struct errors on short buffers; keep the cause
            raise CorruptLogError(
                f"{self._source}: topic {self._topic} at {format_time_ns(self._t_ns)}: "
                f"cannot deserialise {self._msgtype}: {exc}"
            ) from exc


class _Sqlite3Storage:
    """rosbag2 sqlite3 storage (.db3) read with the standard library, following rosbags' storage protocol.

    Differs from rosbags' own sqlite3 storage in one way: a `message_definitions` row whose encoding is empty
    or unknown (rosbag2 writes encoding '' and an empty text when a type was missing at record time) becomes
    "no definition" for that type instead of failing the whole log.
    """

    _FORMATS: ClassVar[Mapping[str, MessageDefinitionFormat]] = {
        "ros2msg": MessageDefinitionFormat.MSG, "ros2idl": MessageDefinitionFormat.IDL,
    }

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self.connections: list[Connection] = []
        self.metadata = ReaderMetadata(0, 2**63 - 1, 0, 0, None, None, None, None)
        self._db: sqlite3.Connection | None = None

    def open(self) -> None:
        """Open the database read-only and list its topics, definitions and message counts."""
        try:
            self._db = sqlite3.connect(f"{self.path.resolve().as_uri()}?mode=ro&immutable=1", uri=True,
                                       check_same_thread=False)
            self._load()
        except sqlite3.Error as exc:
            self.close()
            raise Ros2ReaderError(f"cannot read rosbag2 database {self.path}: {exc}") from exc
        except BaseException:
            self.close()
            raise

    def _load(self) -> None:
        db = self._db
        assert db is not None
        tables = {row[0] for row in db.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
        if not {"topics", "messages"} <= tables:
            raise Ros2ReaderError(f"{self.path}: not a rosbag2 database (no topics and messages tables)")
        definitions: dict[str, MessageDefinition] = {}
        if "message_definitions" in tables:
            for name, encoding, text in db.execute(
                "SELECT topic_type, encoding, encoded_message_definition FROM message_definitions ORDER BY id"
            ):
                fmt = self._FORMATS.get(encoding or "", MessageDefinitionFormat.NONE)
                stored = (text or "") if fmt is not MessageDefinitionFormat.NONE else ""
                definitions.setdefault(name, MessageDefinition(fmt, stored))
        columns = {row[1] for row in db.execute("PRAGMA table_info(topics)")}
        qos = "offered_qos_profiles" if "offered_qos_profiles" in columns else "''"
        digest = "type_description_hash" if "type_description_hash" in columns else "''"
        counts = dict(db.execute("SELECT topic_id, COUNT(*) FROM messages GROUP BY topic_id"))
        none = MessageDefinition(MessageDefinitionFormat.NONE, "")
        self.connections = [
            Connection(cid, topic, msgtype, definitions.get(msgtype, none), digest_value or "", counts.get(cid, 0),
                       ConnectionExtRosbag2(fmt, parse_qos(qos_value or [])), self)
            for cid, topic, msgtype, fmt, qos_value, digest_value in db.execute(
                f"SELECT id, name, type, serialization_format, {qos}, {digest} FROM topics ORDER BY id"
            )
        ]
        start, end, total = db.execute("SELECT MIN(timestamp), MAX(timestamp), COUNT(*) FROM messages").fetchone()
        if total:
            self.metadata = ReaderMetadata(end + 1 - start, start, end + 1, total, None, None, None, None)

    def close(self) -> None:
        """Close the database."""
        db, self._db = self._db, None
        self.connections = []
        if db is not None:
            db.close()

    def messages(self, connections: Collection[Connection], start: int | None = None,
                 stop: int | None = None) -> Iterator[tuple[Connection, int, bytes]]:
        """(connection, log time ns, raw bytes) for `connections` in timestamp order, within [start, stop)."""
        assert self._db is not None
        by_id = {c.id: c for c in self.connections}
        ids = sorted({c.id for c in connections})
        query = f"SELECT topic_id, timestamp, data FROM messages WHERE topic_id IN ({','.join('?' * len(ids))})"
        args: list[int] = list(ids)
        if start is not None:
            query += " AND timestamp >= ?"
            args.append(start)
        if stop is not None:
            query += " AND timestamp < ?"
            args.append(stop)
        for cid, t_ns, data in self._db.execute(query + " ORDER BY timestamp", args):
            yield by_id[cid], t_ns, data


class _Rosbag2Directory(DirectoryReader):
    """rosbags' rosbag2 folder reader with travdata's sqlite3 storage."""

    STORAGE_PLUGINS: ClassVar[Mapping[str, Any]] = {"mcap": Rosbag2McapStorage, "sqlite3": _Sqlite3Storage}


class _Rosbag2Reader(Ros2Reader):
    """rosbags' rosbag2 reader (folder, .db3 or .mcap file) with travdata's sqlite3 storage."""

    STORAGE_PLUGINS: ClassVar[Mapping[str, Any]] = {
        "dir": _Rosbag2Directory, ".mcap": Rosbag2McapStorage, ".db3": _Sqlite3Storage,
    }


__all__ = ["RosbagsLogReader"]
