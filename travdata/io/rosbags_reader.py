"""Log backend on rosbags: ROS1 bags (plain or compressed) and rosbag2 folders (sqlite3 or mcap storage)."""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from pathlib import Path

from rosbags.highlevel import AnyReader, AnyReaderError

from travdata.errors import CorruptLogError, TravdataError
from travdata.io.log_types import LogMessage, TopicInfo, ros2_type_name
from travdata.io.timefmt import format_time_ns
from travdata.io.typestores import default_typestore


class RosbagsLogReader:
    """One log from ROS1 bag files, or from one or more rosbag2 folders / storage files, in log-time order."""

    def __init__(self, paths: Iterable[Path], format_name: str) -> None:
        self.paths = tuple(Path(p) for p in paths)
        self.format_name = format_name
        ros1 = all(p.suffix == ".bag" for p in self.paths)
        try:
            self._reader = AnyReader(list(self.paths), default_typestore=default_typestore(ros1))
            self._reader.open()
        except (AnyReaderError, OSError, ValueError, KeyError, IndexError) as exc:
            raise CorruptLogError(
                f"cannot open {self._describe()} as {format_name}: {exc or type(exc).__name__}. "
                "Is the file complete (not truncated) and of this format?"
            ) from exc
        self._owner_path = {}
        for conn, path in self._connection_paths():
            self._owner_path[id(conn.owner)] = path

    def _describe(self) -> str:
        return ", ".join(str(p) for p in self.paths)

    def _connection_paths(self) -> Iterator[tuple[object, Path]]:
        for reader, path in zip(self._reader.readers, self.paths, strict=True):
            for conn in reader.connections:
                yield conn, path

    def topics(self, with_times: bool = False) -> dict[str, TopicInfo]:
        """Topic name -> TopicInfo; `with_times` adds first/last times at the cost of one raw pass."""
        counts: dict[str, int] = {}
        types: dict[str, str] = {}
        for conn in self._reader.connections:
            counts[conn.topic] = counts.get(conn.topic, 0) + conn.msgcount
            types[conn.topic] = ros2_type_name(conn.msgtype)
        first, last = self._first_last_times() if with_times else ({}, {})
        return {
            name: TopicInfo(name, types[name], counts[name], first.get(name), last.get(name)) for name in sorted(counts)
        }

    def _first_last_times(self) -> tuple[dict[str, int], dict[str, int]]:
        first: dict[str, int] = {}
        last: dict[str, int] = {}
        try:
            for conn, t_ns, _raw in self._reader.messages():
                first.setdefault(conn.topic, t_ns)
                last[conn.topic] = t_ns
        except TravdataError:
            raise
        except Exception as exc:  # rosbags raises many types on damaged chunks; add context, keep the cause
            raise CorruptLogError(f"{self._describe()}: damaged data while indexing: {exc}") from exc
        return first, last

    def messages(self, topics: Iterable[str]) -> Iterator[LogMessage]:
        """Messages on `topics` in log-time order; decode() deserialises with the log's own definitions."""
        wanted = set(topics)
        conns = [c for c in self._reader.connections if c.topic in wanted]
        if not conns:
            return
        deserialize = self._reader.deserialize
        last_ok_ns: int | None = None
        last_topic = "?"
        iterator = self._reader.messages(connections=conns)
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
            conn, t_ns, raw = item
            last_ok_ns, last_topic = t_ns, conn.topic
            source = self._owner_path.get(id(conn.owner), self.paths[0])
            yield LogMessage(
                topic=conn.topic,
                msgtype=ros2_type_name(conn.msgtype),
                log_time_ns=t_ns,
                source=source,
                size_bytes=len(raw),
                deserialize=_Deserializer(deserialize, raw, conn.msgtype, source, conn.topic, t_ns),
            )

    def close(self) -> None:
        """Close all files."""
        if self._reader.stack is not None:
            self._reader.close()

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


__all__ = ["RosbagsLogReader"]
