"""A log with one NaN or infinite value on a mapped topic fails to convert, naming file, topic and time, and writes
nothing; values a documented policy calls "not provided" do not fail it."""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from convert_helpers import column, convert, load, sample_log

from travdata.errors import CorruptLogError
from travdata.io.convert.sample_log import T0_NS, SampleLogSpec
from travdata.io.timefmt import format_time_ns

SPEC = SampleLogSpec(duration_s=1.5)
AFTER_NS = T0_NS + 500_000_000
"""The first message on the topic at or after this log time gets the bad value."""


def _set_array(msg: Any, field: str, index: int, value: float) -> None:
    values = np.array(getattr(msg, field), dtype=getattr(msg, field).dtype)
    values[index] = value
    setattr(msg, field, values)


def _gt_friction(m: Any, v: float) -> None:
    m.friction = np.float32(v)


def _loco_phase(m: Any, v: float) -> None:
    m.gait_phase = np.float32(v)


# (topic, how to put the value in, a fragment the error must hold)
CASES: dict[str, tuple[str, Callable[[Any, float], None], str]] = {
    "imu-orientation": ("/imu/data", lambda m, v: setattr(m.orientation, "w", v), "Imu orientation"),
    "imu-angular-velocity": ("/imu/data", lambda m, v: setattr(m.angular_velocity, "y", v), "Imu angular_velocity"),
    "imu-linear-acceleration": ("/imu/data", lambda m, v: setattr(m.linear_acceleration, "z", v),
                                "Imu linear_acceleration"),
    "joint-position": ("/joint_states", lambda m, v: _set_array(m, "position", 3, v),
                       "JointState position has non-finite values: FL_hip_joint="),
    "joint-velocity": ("/joint_states", lambda m, v: _set_array(m, "velocity", 5, v),
                       "JointState velocity has non-finite values: FL_calf_joint="),
    "command": ("/cmd_vel", lambda m, v: setattr(m.linear, "x", v), "Twist has non-finite values: vx="),
    "goal": ("/goal_pose", lambda m, v: setattr(m.pose.position, "y", v), "PoseStamped goal"),
    "odometry": ("/odom", lambda m, v: setattr(m.twist.twist.angular, "z", v), "Odometry"),
    "locomotion-targets": ("/locomotion/state", lambda m, v: _set_array(m, "joint_targets", 0, v),
                           "LocomotionState joint_targets"),
    "locomotion-phase": ("/locomotion/state", _loco_phase, "LocomotionState gait_phase"),
    "ground-truth": ("/ground_truth", _gt_friction, "GroundTruth friction"),
}


class _OneBadMessage:
    """A sample-log edit that puts `value` into the first message on `topic` at or after AFTER_NS."""

    def __init__(self, topic: str, put: Callable[[Any, float], None], value: float) -> None:
        self.topic, self.put, self.value = topic, put, value
        self.time_ns: int | None = None

    def __call__(self, topic: str, t_ns: int, msg: Any) -> Any:
        if topic == self.topic and self.time_ns is None and (t_ns >= AFTER_NS or topic == "/goal_pose"):
            self.put(msg, self.value)
            self.time_ns = t_ns
        return msg


def _digest(path: Path) -> str:
    files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
    return hashlib.sha256(b"".join(p.read_bytes() for p in files)).hexdigest()


def _assert_fails_naming_file_topic_time(log: Path, out: Path, topic: str, time_ns: int, fragment: str) -> None:
    before = _digest(log)
    with pytest.raises(CorruptLogError) as err:
        convert([log], out)
    message = str(err.value)
    assert str(log) in message, message
    assert f"topic {topic}" in message and format_time_ns(time_ns) in message, message
    assert fragment in message, message
    assert "\n" not in message
    assert not out.exists()
    assert [p.name for p in out.parent.iterdir() if p.name.startswith(f".{out.name}")] == []
    assert _digest(log) == before


@pytest.mark.parametrize("value", [math.nan, math.inf], ids=["nan", "inf"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_nonfinite_value_fails_the_log(tmp_path: Path, case: str, value: float) -> None:
    topic, put, fragment = CASES[case]
    edit = _OneBadMessage(topic, put, value)
    log = sample_log(tmp_path, "mcap", SPEC, edit=edit)
    assert edit.time_ns is not None
    _assert_fails_naming_file_topic_time(log, tmp_path / "out", topic, edit.time_ns, fragment)


@pytest.mark.parametrize("fmt", ["ros1", "rosbag2", "mcap-ros1", "rosbag2-mcap"])
def test_nonfinite_imu_fails_the_log_in_every_format(tmp_path: Path, fmt: str) -> None:
    topic, put, fragment = CASES["imu-angular-velocity"]
    edit = _OneBadMessage(topic, put, -math.inf)
    log = sample_log(tmp_path, fmt, SPEC, edit=edit)
    assert edit.time_ns is not None
    _assert_fails_naming_file_topic_time(log, tmp_path / "out", topic, edit.time_ns, fragment)


def _nan_effort(topic: str, t_ns: int, msg: Any) -> Any:
    if topic == "/joint_states":
        msg.effort = np.full(len(msg.name), np.nan)
    return msg


def test_nan_effort_is_not_a_dataset_value_and_converts(tmp_path: Path) -> None:
    log = sample_log(tmp_path, "mcap", SPEC, edit=_nan_effort)
    out = tmp_path / "out"
    result = convert([log], out)
    assert result.summaries[0].frames > 0
    dataset = load(out)
    assert np.isfinite(column(dataset, "observation.joints.position")).all()
