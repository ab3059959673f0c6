"""Decides which backend reads a log and groups the user's paths into logs."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from travdata.errors import TravdataError
from travdata.io.logs.log_types import LogReader
from travdata.io.logs.rosbags_reader import RosbagsLogReader

LOG_SUFFIXES = (".bag", ".mcap", ".db3")


@dataclass(frozen=True)
class LogFiles:
    """The files of one log (split bags form one log) and the kind that reads them."""

    kind: str
    """'ros1', 'rosbag2' or 'mcap'."""
    files: tuple[Path, ...]

    @property
    def name(self) -> str:
        """A short name for progress bars and summaries."""
        first = self.files[0]
        if self.kind == "rosbag2":
            return first.name
        return first.name if len(self.files) == 1 else f"{first.name} (+{len(self.files) - 1} split files)"


def _is_rosbag2_dir(path: Path) -> bool:
    return path.is_dir() and (path / "metadata.yaml").exists()


def discover_log(path: Path) -> LogFiles:
    """The log at `path`: a .bag/.mcap/.db3 file, a rosbag2 folder, or a folder of split .bag or .mcap files."""
    path = Path(path)
    if not path.exists():
        raise TravdataError(f"{path}: no such file or folder")
    if _is_rosbag2_dir(path):
        return LogFiles("rosbag2", (path,))
    if path.is_dir():
        bags = sorted(path.glob("*.bag"))
        mcaps = sorted(path.glob("*.mcap"))
        if bags and not mcaps:
            return LogFiles("ros1", tuple(bags))
        if mcaps and not bags:
            return LogFiles("mcap", tuple(mcaps))
        if bags and mcaps:
            raise TravdataError(f"{path}: folder mixes .bag and .mcap files; give them as separate logs")
        raise TravdataError(f"{path}: folder holds no metadata.yaml, .bag or .mcap files")
    if path.suffix == ".bag":
        return LogFiles("ros1", (path,))
    if path.suffix == ".mcap":
        return LogFiles("mcap", (path,))
    if path.suffix == ".db3":
        return LogFiles("rosbag2", (path,))
    raise TravdataError(f"{path}: unknown log format (expected one of {', '.join(LOG_SUFFIXES)} or a rosbag2 folder)")


def group_logs(paths: Sequence[Path]) -> list[LogFiles]:
    """Each path is one log; a folder of split bags is one log with its files in time order."""
    logs = [discover_log(Path(p)) for p in paths]
    seen: set[Path] = set()
    for log in logs:
        for f in log.files:
            resolved = f.resolve()
            if resolved in seen:
                raise TravdataError(f"{f}: given twice")
            seen.add(resolved)
    return logs


def open_log(log: LogFiles) -> LogReader:
    """A reader for `log`, choosing the faster backend per case.

    ROS1 bags and rosbag2 folders go through rosbags. Plain MCAP files (ros1msg or ros2msg) go through the mcap
    reader, which deserialises small messages with rosbags and large ones with mcap-ros*-support: on a plain
    ROS2 MCAP that beats either library alone (bench/readers.py). An MCAP with channels of other encodings
    (protobuf, json, ...) opens too; those channels are in `unreadable_topics()`.
    """
    if log.kind == "ros1":
        return RosbagsLogReader(log.files, "ROS1 bag")
    if log.kind == "rosbag2":
        return RosbagsLogReader(log.files, "rosbag2")
    # lazy: mcap and its ROS1/ROS2 decoders (~100 ms) load only for a plain MCAP file, so inspecting a bag is quicker
    from travdata.io.logs.mcap_reader import McapLogReader, mcap_schema_encodings

    encodings: set[str] = set()
    for f in log.files:
        encodings |= mcap_schema_encodings(f)
    readable = encodings & {"ros1msg", "ros2msg", "ros2idl"}
    if "ros2idl" in encodings and encodings <= {"ros2msg", "ros2idl"}:
        return RosbagsLogReader(log.files, "MCAP (ros2idl)")
    # Channels of other encodings (protobuf, json, schemaless...) are listed by unreadable_topics(), not decoded.
    return McapLogReader(log.files, f"MCAP ({', '.join(sorted(readable or encodings) or ['schemaless'])})")


__all__ = ["LOG_SUFFIXES", "LogFiles", "discover_log", "group_logs", "open_log"]
