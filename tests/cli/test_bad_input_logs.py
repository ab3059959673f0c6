"""`travdata convert logs` on logs with bad values or undecodable channels, through the real CLI entry point.

A NaN or infinite value on a mapped topic: exit 2, one line naming file, topic and time, nothing written, the log
untouched. A channel travdata cannot decode on an unmapped topic (protobuf, an empty rosbag2 definition): the log
converts. A mapped topic whose definition is broken: exit 2, one line naming file and topic.
"""

from __future__ import annotations

import json
import math
import sqlite3
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from bad_input_helpers import assert_one_line_error, run_cli, tree_state
from helpers.mcap_copy import ExtraChannel, copy_mcap

from travdata.io.convert.sample_log import T0_NS, SampleLogSpec, write_sample_log
from travdata.io.output_dir import is_dataset_dir
from travdata.io.timefmt import format_time_ns

SPEC = SampleLogSpec(duration_s=1.5)
EXTRA = "/extra"


def _convert(log: Path, out: Path) -> list[str]:
    return ["convert", "logs", str(log), "--out", str(out), "--executor", "inline"]


class _NonFinite:
    """Sample-log edit: `value` into one field of the first message on `topic` at or after 0.5 s."""

    def __init__(self, topic: str, field: str, value: float) -> None:
        self.topic, self.field, self.value = topic, field, value
        self.time_ns: int | None = None

    def __call__(self, topic: str, t_ns: int, msg: Any) -> Any:
        if topic == self.topic and self.time_ns is None and (t_ns >= T0_NS + 500_000_000 or topic == "/goal_pose"):
            *path, last = self.field.split(".")
            parent = msg
            for name in path[:-1]:
                parent = getattr(parent, name)
            if last.isdigit():  # "array.index": replace one element of a top-level array field
                values = np.array(getattr(parent, path[-1]), dtype=np.float64)
                values[int(last)] = self.value
                setattr(parent, path[-1], values)
            else:
                setattr(getattr(parent, path[-1]) if path else parent, last, self.value)
            self.time_ns = t_ns
        return msg


@pytest.mark.parametrize(
    ("fmt", "topic", "field", "value", "fragment"),
    [
        ("mcap", "/imu/data", "angular_velocity.x", math.nan, "Imu angular_velocity has non-finite values: x=nan"),
        ("rosbag2", "/imu/data", "linear_acceleration.z", math.inf, "Imu linear_acceleration"),
        ("ros1", "/joint_states", "position.2", -math.inf, "FR_calf_joint=-inf"),
        ("mcap", "/cmd_vel", "angular.z", math.nan, "Twist has non-finite values: yaw_rate=nan"),
        ("mcap-ros1", "/goal_pose", "pose.position.x", math.inf, "PoseStamped goal"),
    ],
    ids=["imu-nan-mcap", "imu-inf-rosbag2", "joint-inf-ros1", "command-nan-mcap", "goal-inf-mcap-ros1"],
)
def test_nonfinite_value_is_one_line_and_writes_nothing(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                        monkeypatch: pytest.MonkeyPatch, fmt: str, topic: str,
                                                        field: str, value: float, fragment: str) -> None:
    edit = _NonFinite(topic, field, value)
    log = write_sample_log(tmp_path / ("log" if fmt.startswith("rosbag2") else "log.bag" if fmt == "ros1"
                                       else "log.mcap"), fmt, SPEC, edit=edit)
    assert edit.time_ns is not None
    before = tree_state(tmp_path)
    out = tmp_path / "out"
    outcome = run_cli(_convert(log, out), capsys, monkeypatch)
    assert_one_line_error(outcome, str(log), f"topic {topic}", format_time_ns(edit.time_ns), fragment)
    assert tree_state(tmp_path) == before


def _with_protobuf_channel(src: Path, dst: Path) -> Path:
    """`src` (an MCAP) copied with mcap's Writer plus a protobuf channel on /extra (a message after each /odom)."""
    schema = ("robot.Status", "protobuf", b"\n\x0cstatus.proto")
    return copy_mcap(src, dst, extra=ExtraChannel(EXTRA, "protobuf", b"\x08\x01", schema, after_topic="/odom"))


def _with_empty_definition(src: Path, dst: Path) -> Path:
    """`src` (a rosbag2 sqlite3 folder) rewritten with rosbags' Writer plus /extra of a type whose definition is
    empty, stored as rosbag2 stores a type it could not find (encoding '' and no text)."""
    from rosbags.rosbag2 import Reader, Writer

    with Reader(src) as reader, Writer(dst, version=9) as writer:
        conns = {c.id: writer.add_connection(c.topic, c.msgtype, msgdef=c.msgdef.data, rihs01=c.digest)
                 for c in reader.connections}
        extra = writer.add_connection(EXTRA, "robot_msgs/msg/Status", msgdef="", rihs01="RIHS01_" + "0" * 64)
        for conn, t_ns, raw in reader.messages():
            writer.write(conns[conn.id], t_ns, raw)
            if conn.topic == "/odom":
                writer.write(extra, t_ns, b"\x00\x01\x00\x00\x01\x00\x00\x00")
    (db,) = dst.glob("*.db3")
    with sqlite3.connect(db) as con:
        con.execute("UPDATE message_definitions SET encoding = '' WHERE encoded_message_definition = ''")
    con.close()
    return dst


@pytest.mark.parametrize("kind", ["mcap-protobuf", "rosbag2-empty-definition"])
def test_undecodable_unmapped_channel_converts(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                               monkeypatch: pytest.MonkeyPatch, kind: str) -> None:
    if kind == "mcap-protobuf":
        log = _with_protobuf_channel(write_sample_log(tmp_path / "src.mcap", "mcap", SPEC), tmp_path / "log.mcap")
    else:
        log = _with_empty_definition(write_sample_log(tmp_path / "src", "rosbag2", SPEC), tmp_path / "log")
    before = tree_state(log)
    out = tmp_path / "out"
    outcome = run_cli(_convert(log, out), capsys, monkeypatch)
    assert outcome.exit_code == 0, outcome.stderr
    assert is_dataset_dir(out)
    assert tree_state(log) == before


def test_inspect_lists_an_undecodable_channel(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    log = _with_protobuf_channel(write_sample_log(tmp_path / "src.mcap", "mcap", SPEC), tmp_path / "log.mcap")
    outcome = run_cli(["convert", "inspect", str(log)], capsys, monkeypatch)
    assert outcome.exit_code == 0, outcome.stderr
    assert EXTRA in outcome.stdout and "/odom" in outcome.stdout
    assert f"not decodable, skipped unless mapped: {EXTRA}" in outcome.stdout
    outcome = run_cli(["convert", "inspect", "--json", str(log)], capsys, monkeypatch)
    topics = {t["topic"]: t for t in json.loads(outcome.stdout)[0]["topics"]}
    assert topics[EXTRA]["serialization"] == "protobuf" and topics[EXTRA]["unreadable"]
    assert topics["/odom"]["unreadable"] is None and topics["/odom"]["serialization"] == "cdr"


def test_mapped_topic_with_a_broken_definition_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    from rosbags.rosbag1 import Reader, Writer

    src = write_sample_log(tmp_path / "src.bag", "ros1", SPEC)
    log = tmp_path / "log.bag"
    with Reader(src) as reader, Writer(log) as writer:
        conns = {}
        for c in reader.connections:
            msgdef = "std_msgs/Header header\n][ not a definition {\n" if c.topic == "/odom" else c.msgdef.data
            conns[c.id] = writer.add_connection(c.topic, c.msgtype, msgdef=msgdef, md5sum=c.digest)
        for conn, t_ns, raw in reader.messages():
            writer.write(conns[conn.id], t_ns, raw)
    before = tree_state(tmp_path)
    outcome = run_cli(_convert(log, tmp_path / "out"), capsys, monkeypatch)
    assert_one_line_error(outcome, str(log), "/odom", "nav_msgs/msg/Odometry")
    assert tree_state(tmp_path) == before
