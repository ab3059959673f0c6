"""Channels travdata cannot decode (protobuf, json, empty or broken definitions) do not stop a log from converting.

Each log is travdata's sample log, copied record by record with the format's own writer (mcap, rosbags' rosbag2
and rosbag1 writers) plus one extra channel that cannot be decoded, as real robots' logs have them.
"""

from __future__ import annotations

import sqlite3
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from convert_helpers import column, convert, load, sample_log
from helpers.mcap_copy import ExtraChannel, copy_mcap
from mcap.writer import Writer as McapWriter

from travdata.errors import UnknownMessageTypeError
from travdata.io.convert.sample_log import T0_NS, SampleLogSpec, gyro
from travdata.io.logs.open_log import discover_log, open_log

SPEC = SampleLogSpec(duration_s=1.5)
EXTRA = "/extra"
EXTRA_TYPE = "my_robot_msgs/msg/Custom"
EXTRA_TIMES_NS = [T0_NS + k * 100_000_000 for k in range(10)]


def _protobuf_channel(writer: McapWriter) -> int:
    schema = writer.register_schema("my_robot.Custom", "protobuf", b"\n\x0ccustom.proto\x12\x08my_robot")
    return writer.register_channel(EXTRA, "protobuf", schema)


PAYLOAD = b"\x08\x96\x01\x12\x03abc"
"""The bytes of every message on the extra channel (8 bytes, a valid protobuf message)."""


def _extra(encoding: str, schema: tuple[str, str, bytes] | None = None) -> ExtraChannel:
    return ExtraChannel(EXTRA, encoding, PAYLOAD, schema, times_ns=tuple(EXTRA_TIMES_NS))


PROTOBUF = _extra("protobuf", ("my_robot.Custom", "protobuf", b"\n\x0ccustom.proto\x12\x08my_robot"))
JSON_SCHEMALESS = _extra("json")
EMPTY_ROS2MSG = _extra("cdr", (EXTRA_TYPE, "ros2msg", b""))
BROKEN_ROS1MSG = _extra("ros1", (EXTRA_TYPE.replace("/msg/", "/"), "ros1msg", b"uint32 count\nLaser scan\n"))


def _copy_rosbag2(src: Path, dst: Path, storage: str, empty_type: str | None = None, extra_msgdef: str = "") -> Path:
    """`src` rewritten with rosbags' rosbag2 Writer plus a /extra connection whose definition is `extra_msgdef`
    (empty: as rosbag2 records a type it cannot find) under a hash of zeros; `empty_type` also empties the
    definition of that existing type."""
    from rosbags.rosbag2 import Reader, StoragePlugin, Writer

    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    with Reader(src) as reader, Writer(dst, version=9, storage_plugin=plugin) as writer:
        conns = {}
        for conn in reader.connections:
            msgdef = "" if conn.msgtype == empty_type else conn.msgdef.data
            conns[conn.id] = writer.add_connection(conn.topic, conn.msgtype, msgdef=msgdef, rihs01=conn.digest)
        extra = writer.add_connection(EXTRA, EXTRA_TYPE, msgdef=extra_msgdef, rihs01="RIHS01_" + "0" * 64)
        for t_ns in EXTRA_TIMES_NS:
            writer.write(extra, t_ns, b"\x00\x01\x00\x00\x07\x00\x00\x00")
        for conn, t_ns, raw in reader.messages():
            writer.write(conns[conn.id], t_ns, raw)
    if storage == "sqlite3":
        # rosbag2 itself stores encoding '' (not 'ros2msg') beside the empty text; rosbags' writer cannot say so.
        (db,) = dst.glob("*.db3")
        with sqlite3.connect(db) as con:
            con.execute("UPDATE message_definitions SET encoding = '' WHERE encoded_message_definition = ''")
        con.close()
    return dst


def _copy_ros1(src: Path, dst: Path, msgdef: str) -> Path:
    """`src` rewritten with rosbags' rosbag1 Writer plus a /extra connection with definition `msgdef`."""
    from rosbags.rosbag1 import Reader, Writer

    with Reader(src) as reader, Writer(dst) as writer:
        conns = {}
        for conn in reader.connections:
            conns[conn.id] = writer.add_connection(conn.topic, conn.msgtype, msgdef=conn.msgdef.data,
                                                   md5sum=conn.digest)
        extra = writer.add_connection(EXTRA, EXTRA_TYPE, msgdef=msgdef, md5sum="0" * 32)
        for t_ns in EXTRA_TIMES_NS:
            writer.write(extra, t_ns, b"\x07\x00\x00\x00")
        for conn, t_ns, raw in reader.messages():
            writer.write(conns[conn.id], t_ns, raw)
    return dst


CASES: dict[str, tuple[str, Callable[[Path, Path], Path], str]] = {
    "mcap-protobuf": ("mcap", lambda s, d: copy_mcap(s, d / "log.mcap", extra=PROTOBUF), "'protobuf'"),
    "mcap-ros1-protobuf": ("mcap-ros1", lambda s, d: copy_mcap(s, d / "log.mcap", extra=PROTOBUF),
                           "'protobuf'"),
    "mcap-json-schemaless": ("mcap", lambda s, d: copy_mcap(s, d / "log.mcap", extra=JSON_SCHEMALESS),
                             "no schema"),
    "mcap-empty-ros2msg": ("mcap", lambda s, d: copy_mcap(s, d / "log.mcap", extra=EMPTY_ROS2MSG), "empty"),
    "mcap-ros1-broken-ros1msg": ("mcap-ros1", lambda s, d: copy_mcap(s, d / "log.mcap", extra=BROKEN_ROS1MSG),
                                 "does not define"),
    "rosbag2-sqlite3-empty-definition": ("rosbag2", lambda s, d: _copy_rosbag2(s, d / "bag", "sqlite3"),
                                         "no message definition"),
    "rosbag2-mcap-empty-definition": ("rosbag2-mcap", lambda s, d: _copy_rosbag2(s, d / "bag", "mcap"),
                                      "is empty"),
    "rosbag2-hash-mismatch": ("rosbag2-mcap",
                              lambda s, d: _copy_rosbag2(s, d / "bag", "mcap", extra_msgdef="int32 count\n"),
                              "does not match the type hash"),
    "ros1-empty-definition": ("ros1", lambda s, d: _copy_ros1(s, d / "log.bag", ""), "is empty"),
    "ros1-garbled-definition": ("ros1", lambda s, d: _copy_ros1(s, d / "log.bag", "float64 x\n][ not a msg {"),
                                "my_robot_msgs/msg/Custom"),
}


@pytest.fixture(params=sorted(CASES))
def log_with_extra(request: pytest.FixtureRequest, tmp_path: Path) -> tuple[Path, str]:
    """(log with an undecodable /extra channel beside the sample topics, a fragment of the expected reason)."""
    fmt, copy, reason = CASES[request.param]
    src = sample_log(tmp_path / "src", fmt, SPEC)
    (tmp_path / "dst").mkdir()
    return copy(src, tmp_path / "dst"), reason


def test_undecodable_channel_is_listed_with_its_reason(log_with_extra: tuple[Path, str]) -> None:
    log, reason = log_with_extra
    with open_log(discover_log(log)) as reader:
        unreadable = reader.unreadable_topics()
        topics = reader.topics()
    assert list(unreadable) == [EXTRA]
    assert reason in unreadable[EXTRA] and "\n" not in unreadable[EXTRA]
    assert topics[EXTRA].count == len(EXTRA_TIMES_NS)
    assert {"/odom", "/imu/data", "/camera/color/image_raw"} <= set(topics)


def test_messages_refuses_an_undecodable_topic(log_with_extra: tuple[Path, str]) -> None:
    log, reason = log_with_extra
    with open_log(discover_log(log)) as reader, pytest.raises(UnknownMessageTypeError) as err:
        next(iter(reader.messages(["/odom", EXTRA])))
    message = str(err.value)
    assert str(log) in message and f"topic {EXTRA}" in message and reason in message


def test_log_with_an_undecodable_channel_converts(log_with_extra: tuple[Path, str], tmp_path: Path) -> None:
    log, _reason = log_with_extra
    out = tmp_path / "out"
    result = convert([log], out)
    assert result.failed == {}
    dataset = load(out)
    assert dataset.num_frames == result.summaries[0].frames > 0
    assert np.isfinite(column(dataset, "observation.imu.angular_velocity")).all()


def test_times_and_sizes_cover_the_undecodable_channel(tmp_path: Path) -> None:
    src = sample_log(tmp_path / "src", "mcap", SPEC)
    (tmp_path / "dst").mkdir()
    log = copy_mcap(src, tmp_path / "dst" / "log.mcap", extra=PROTOBUF)
    with open_log(discover_log(log)) as reader:
        info = reader.topics(with_times=True)[EXTRA]
    assert (info.first_ns, info.last_ns, info.encoding) == (EXTRA_TIMES_NS[0], EXTRA_TIMES_NS[-1], "protobuf")
    assert info.total_bytes == 8 * len(EXTRA_TIMES_NS)


@pytest.mark.parametrize("fmt", ["rosbag2", "rosbag2-mcap"])
def test_empty_definition_of_a_standard_type_falls_back_to_the_builtin_one(tmp_path: Path, fmt: str) -> None:
    src = sample_log(tmp_path / "src", fmt, SPEC)
    (tmp_path / "dst").mkdir()
    log = _copy_rosbag2(src, tmp_path / "dst" / "bag", "mcap" if fmt == "rosbag2-mcap" else "sqlite3",
                        empty_type="sensor_msgs/msg/Imu")
    with open_log(discover_log(log)) as reader:
        assert list(reader.unreadable_topics()) == [EXTRA]
        first = next(iter(reader.messages(["/imu/data"]))).decode()
    expected = gyro(np.array([0.0]))[0]
    got = [first.angular_velocity.x, first.angular_velocity.y, first.angular_velocity.z]
    assert np.allclose(got, expected)


def test_ros2idl_channel_beside_a_protobuf_one_decodes(tmp_path: Path) -> None:
    log = tmp_path / "idl.mcap"
    idl = "=" * 80 + "\nIDL: my_msgs/msg/Ping\nmodule my_msgs { module msg { struct Ping { int32 count; }; }; };\n"
    with log.open("wb") as stream:
        writer = McapWriter(stream)
        writer.start(profile="ros2", library="travdata tests")
        ping = writer.register_channel("/ping", "cdr", writer.register_schema("my_msgs/msg/Ping", "ros2idl",
                                                                                idl.encode()))
        extra = _protobuf_channel(writer)
        for count in range(3):
            writer.add_message(ping, T0_NS + count, b"\x00\x01\x00\x00" + count.to_bytes(4, "little"), T0_NS)
            writer.add_message(extra, T0_NS + count, b"\x08\x01", T0_NS)
        writer.finish()
    with open_log(discover_log(log)) as reader:
        assert list(reader.unreadable_topics()) == [EXTRA]
        assert [m.decode().count for m in reader.messages(["/ping"])] == [0, 1, 2]
