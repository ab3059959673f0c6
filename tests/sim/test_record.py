"""Recorded logs read back with rosbags' AnyReader: topics, types, rates, stamps, payloads, per format."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from rosbags.highlevel import AnyReader
from rosbags.interfaces import QosDurability
from typer.testing import CliRunner

from travdata.errors import ConfigError
from travdata.sim import record as record_module
from travdata.sim.record import LOG_DELAY_NS, STAMP_OFFSET_NS, TOPICS, RecordSummary, record
from travdata.sim.robot import JOINT_NAMES

SECONDS = 3.0
OUT_NAMES = {"mcap": "run.mcap", "rosbag2": "run", "ros1": "run.bag"}


@pytest.fixture(scope="module", params=sorted(OUT_NAMES))
def recorded(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> tuple[RecordSummary, dict]:
    fmt = request.param
    out = tmp_path_factory.mktemp(fmt) / OUT_NAMES[fmt]
    summary = record(out, scene="sparse", demonstrator="human", seconds=SECONDS, fmt=fmt, seed=1)
    messages: dict[str, list[tuple[int, object]]] = {}
    with AnyReader([out]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        latched = {c.topic for c in reader.connections if _is_latched(c)}
        for conn, log_time, raw in reader.messages():
            messages.setdefault(conn.topic, []).append((log_time, reader.deserialize(raw, conn.msgtype)))
    return summary, {"types": types, "messages": messages, "latched": latched}


def _is_latched(connection: object) -> bool:
    """A ROS1 latching connection, or a ROS2 one offering transient-local durability (as tf2 static publishers)."""
    ext = connection.ext  # type: ignore[attr-defined]
    if hasattr(ext, "latching"):
        return ext.latching == 1
    return any(q.durability == QosDurability.TRANSIENT_LOCAL for q in ext.offered_qos_profiles)


def test_topics_and_types_follow_the_contract(recorded: tuple[RecordSummary, dict]) -> None:
    _summary, log = recorded
    assert log["types"] == {topic: msgtype for topic, (msgtype, _hz) in TOPICS.items()}


@pytest.mark.parametrize("topic", sorted(TOPICS))
def test_rates_follow_the_contract(recorded: tuple[RecordSummary, dict], topic: str) -> None:
    _summary, log = recorded
    count = len(log["messages"][topic])
    nominal = TOPICS[topic][1]
    if nominal == 0:  # latched, published once
        assert count == 1
        return
    assert abs(count - nominal * SECONDS) <= 1 + 0.02 * nominal * SECONDS


def _stamp_ns(msg: object) -> int:
    header = msg.transforms[0].header if hasattr(msg, "transforms") else msg.header  # type: ignore[attr-defined]
    return header.stamp.sec * 1_000_000_000 + header.stamp.nanosec


def test_tf_static_is_the_first_message_and_latched(recorded: tuple[RecordSummary, dict]) -> None:
    _summary, log = recorded
    ((log_time, msg),) = log["messages"]["/tf_static"]
    assert log_time == _stamp_ns(msg) == STAMP_OFFSET_NS
    assert log_time <= min(t for msgs in log["messages"].values() for t, _m in msgs)
    assert log["latched"] == {"/tf_static"}


@pytest.mark.parametrize("topic", sorted(t for t in TOPICS if t not in ("/cmd_vel", "/tf_static")))
def test_log_time_is_stamp_plus_one_ms_from_the_sim_epoch(recorded: tuple[RecordSummary, dict], topic: str) -> None:
    _summary, log = recorded
    for log_time, msg in log["messages"][topic]:
        assert log_time == _stamp_ns(msg) + LOG_DELAY_NS
        assert STAMP_OFFSET_NS <= _stamp_ns(msg) <= STAMP_OFFSET_NS + int((SECONDS + 0.1) * 1e9)


def test_imu_is_evenly_spread_at_200_hz(recorded: tuple[RecordSummary, dict]) -> None:
    _summary, log = recorded
    gaps = np.diff([_stamp_ns(m) for _t, m in log["messages"]["/imu/data"]]) / 1e6
    assert gaps.min() >= 4.0 and gaps.max() <= 6.0 and gaps.mean() == pytest.approx(5.0, abs=0.05)
    acc_z = np.mean([m.linear_acceleration.z for _t, m in log["messages"]["/imu/data"]])
    assert acc_z == pytest.approx(9.81, abs=0.5)  # gravity included: the trunk does not fall on average


def test_colour_and_depth_share_stamps_and_encodings(recorded: tuple[RecordSummary, dict]) -> None:
    _summary, log = recorded
    colour = [m for _t, m in log["messages"]["/camera/color/image_raw"]]
    depth = [m for _t, m in log["messages"]["/camera/depth/image_rect_raw"]]
    assert [_stamp_ns(m) for m in colour] == [_stamp_ns(m) for m in depth]
    c, d = colour[-1], depth[-1]
    assert (c.encoding, c.width, c.height, c.header.frame_id) == ("rgb8", 64, 48, "camera_optical_frame")
    assert (d.encoding, d.step, d.header.frame_id) == ("16UC1", 128, "camera_optical_frame")
    mm = np.frombuffer(np.asarray(d.data, np.uint8).tobytes(), "<u2").reshape(48, 64)
    assert 100 < np.median(mm[mm > 0]) < 10_000  # millimetres, not metres
    assert len(np.asarray(c.data)) == 48 * 64 * 3


def test_odometry_and_joint_states_are_consistent(recorded: tuple[RecordSummary, dict]) -> None:
    summary, log = recorded
    odom = [m for _t, m in log["messages"]["/odom"]]
    assert (odom[0].header.frame_id, odom[0].child_frame_id) == ("odom", "base_link")
    xy = np.array([(m.pose.pose.position.x, m.pose.pose.position.y) for m in odom])
    np.testing.assert_allclose(xy[1:], summary.trajectory_xy, atol=1e-9)
    joints = log["messages"]["/joint_states"][-1][1]
    assert list(joints.name) == list(JOINT_NAMES) and len(joints.effort) == 12


def test_controller_state_and_ground_truth_decode(recorded: tuple[RecordSummary, dict]) -> None:
    summary, log = recorded
    loco = log["messages"]["/locomotion/state"][-1][1]
    assert len(loco.joint_targets) == 12 and 0.0 <= loco.gait_phase < 1.0 and len(loco.command) == 3
    gt = [m for _t, m in log["messages"]["/ground_truth"]]
    assert gt[-1].goals_reached == summary.goals_reached
    assert all(0.05 <= m.friction <= 1.0 for m in gt)
    cmd = log["messages"]["/cmd_vel"][-1][1]
    assert cmd.linear.x == pytest.approx(float(loco.command[0]), abs=1e-5)  # /cmd_vel is what was tracked


def test_commands_are_logged_as_issued_at_the_planner_steps(recorded: tuple[RecordSummary, dict]) -> None:
    """/cmd_vel (no header) is logged when the planner step starts, so 5 Hz frames fall on the steps."""
    summary, log = recorded
    steps = summary.steps
    assert steps is not None and len(steps.reward) == round(SECONDS * 5)
    np.testing.assert_allclose(steps.start_s, np.arange(len(steps.reward)) * 0.2, atol=1e-9)
    log_s = [(t - STAMP_OFFSET_NS) / 1e9 for t, _m in log["messages"]["/cmd_vel"]]
    np.testing.assert_allclose(log_s, steps.start_s, atol=1e-9)
    sent = np.array([(m.linear.x, m.linear.y, m.angular.z) for _t, m in log["messages"]["/cmd_vel"]])
    np.testing.assert_allclose(sent, steps.command, atol=1e-9)
    last_odom_s = (_stamp_ns(log["messages"]["/odom"][-1][1]) - STAMP_OFFSET_NS) / 1e9
    assert last_odom_s == pytest.approx(SECONDS + 0.02)  # one control period past the last step's end frame


def test_wrong_suffix_is_refused(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"\.bag"):
        record(tmp_path / "run.mcap", fmt="ros1", seconds=0.2)


def test_cli_records_and_views(tmp_path: Path) -> None:
    from travdata.cli.app import app

    runner = CliRunner()
    log = tmp_path / "cli.mcap"
    result = runner.invoke(app, ["sim", "record", "--scene", "dense", "--seconds", "1", "--out", str(log)])
    assert result.exit_code == 0, result.output
    assert log.exists() and (tmp_path / "cli.mcap.scene.json").exists()
    png = tmp_path / "view.png"
    result = runner.invoke(app, ["sim", "view", "--log", str(log), "--out", str(png)])
    assert result.exit_code == 0, result.output
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # an MCAP log carries its scene inside: the view works without the sidecar, and draws the same picture
    (tmp_path / "cli.mcap.scene.json").unlink()
    again = tmp_path / "view2.png"
    result = runner.invoke(app, ["sim", "view", "--log", str(log), "--out", str(again)])
    assert result.exit_code == 0, result.output
    assert again.read_bytes() == png.read_bytes()


def test_recording_converts_with_the_go1_preset(tmp_path: Path) -> None:
    """End to end as a user runs it: `travdata sim record` then `travdata convert logs`, as subprocesses."""
    import json
    import subprocess
    import sys

    from travdata.io import features as F

    log, dataset = tmp_path / "run.mcap", tmp_path / "dataset"
    cli = [sys.executable, "-m", "travdata.cli.app"]
    subprocess.run([*cli, "sim", "record", "--scene", "sparse", "--seconds", "3", "--out", str(log)], check=True)
    subprocess.run([*cli, "convert", "logs", str(log), "--out", str(dataset)], check=True, capture_output=True)
    info = json.loads((dataset / "meta" / "info.json").read_text())
    for name in (
        F.RGB,
        F.DEPTH,
        F.VELOCITY,
        F.ACTION,
        F.GOAL,
        F.LOCO_JOINT_TARGETS,
        F.LOCO_GAIT_PHASE,
        F.GT_FRICTION,
        F.GT_ON_POOL,
        F.GT_COLLISION,
    ):
        assert name in info["features"], name
    assert info["total_frames"] >= 10


def _not_simulated(*args, **kwargs):
    raise AssertionError("the simulation started although the output is refused")


@pytest.mark.parametrize("fmt", sorted(OUT_NAMES))
def test_existing_log_is_refused_before_simulating(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fmt: str) -> None:
    out = tmp_path / OUT_NAMES[fmt]
    if fmt == "rosbag2":
        out.mkdir()
        (out / "metadata.yaml").write_text("old")
    else:
        out.write_bytes(b"old")
    monkeypatch.setattr(record_module, "World", _not_simulated)
    with pytest.raises(ConfigError, match=r"already exists.*--overwrite"):
        record(out, fmt=fmt, seconds=0.2)


def test_stale_scene_file_is_refused_without_overwrite(tmp_path: Path) -> None:
    (tmp_path / "run.mcap.scene.json").write_text("{}")
    with pytest.raises(ConfigError, match=r"scene file .*run\.mcap\.scene\.json already exists"):
        record(tmp_path / "run.mcap", seconds=0.2)


def test_folder_that_is_not_a_rosbag2_log_is_never_replaced(tmp_path: Path) -> None:
    out = tmp_path / "photos"
    out.mkdir()
    (out / "holiday.jpg").write_bytes(b"jpg")
    with pytest.raises(ConfigError, match="not a rosbag2 log"):
        record(out, fmt="rosbag2", seconds=0.2, overwrite=True)
    assert (out / "holiday.jpg").read_bytes() == b"jpg"


def test_overwrite_replaces_an_earlier_recording(tmp_path: Path) -> None:
    out = tmp_path / "run.mcap"
    first = record(out, seconds=0.4, seed=0)
    second = record(out, seconds=0.2, seed=0, overwrite=True)
    assert second.seconds < first.seconds
    with AnyReader([out]) as reader:
        assert reader.duration < 0.4e9
    assert json.loads((tmp_path / "run.mcap.scene.json").read_text())["seconds"] == pytest.approx(second.seconds)


def test_cli_short_out_option_and_refusal_without_overwrite(tmp_path: Path) -> None:
    from travdata.cli.app import app

    log = tmp_path / "cli.mcap"
    args = ["sim", "record", "--scene", "dense", "--seconds", "0.2", "-o", str(log)]
    assert CliRunner().invoke(app, args).exit_code == 0
    before = log.read_bytes()
    refused = CliRunner().invoke(app, args)
    assert refused.exit_code != 0 and isinstance(refused.exception, ConfigError)
    assert log.read_bytes() == before
