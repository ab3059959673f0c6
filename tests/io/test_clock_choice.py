"""Each role's clock: header stamps where they agree, log time otherwise, log time shifted onto a sim clock."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from convert_helpers import column, convert, load, sample_log

from travdata.errors import ConfigError
from travdata.io import features as F
from travdata.io.convert.clock import RoleTimes, choose_clocks
from travdata.io.convert.convert_many import read_provenance
from travdata.io.convert.mapping import load_mapping
from travdata.io.convert.sample_log import LOG_LATENCY_NS, T0_NS, SampleLogSpec, command

NS = 1_000_000_000
SPEC = SampleLogSpec(duration_s=2.0)


def _restamp(message: object, stamp_fn) -> object:
    """`message` with its header stamp replaced by stamp_fn(old stamp in ns)."""
    stamp = message.header.stamp
    total = int(stamp_fn(stamp.sec * NS + stamp.nanosec))
    new_stamp = type(stamp)(sec=total // NS, nanosec=total % NS)
    return dataclasses.replace(message, header=dataclasses.replace(message.header, stamp=new_stamp))


def _sim_clock(rate: float = 1.0):
    """Edit: header stamps in sim time from 0 s (running at `rate` x real time); log times stay wall clock."""
    def edit(topic: str, log_time_ns: int, message: object) -> object:
        if not hasattr(message, "header"):
            return message  # geometry_msgs/Twist on /cmd_vel: only the recorder's wall-clock time
        return _restamp(message, lambda t: (t - T0_NS) * rate)
    return edit


def test_sim_header_clock_puts_a_headerless_command_on_it(tmp_path: Path) -> None:
    log = sample_log(tmp_path, "mcap", SPEC, edit=_sim_clock())
    out = tmp_path / "out"
    (summary,) = convert([log], out).summaries
    assert summary.clock_by_role["command"] == "log+offset"
    assert {c for r, c in summary.clock_by_role.items() if r != "command"} == {"header"}
    assert any("/cmd_vel" in note for note in summary.clock_notes)
    dataset = load(out)
    (start_ns,) = summary.episode_start_ns
    assert start_ns < 10 * NS  # frames are on the sim clock
    t = start_ns / NS + np.asarray(dataset.hf_dataset["timestamp"], dtype=np.float64)
    np.testing.assert_allclose(column(dataset, F.ACTION), command(t, SPEC.cmd_hz), atol=1e-6)


def test_sim_clock_recorded_in_the_metadata(tmp_path: Path) -> None:
    log = sample_log(tmp_path, "mcap", SPEC, edit=_sim_clock())
    out = tmp_path / "out"
    convert([log], out)
    (record,) = read_provenance(out)["logs"]
    assert record["clock_by_role"]["command"] == "log+offset" and record["clock_by_role"]["odometry"] == "header"


def test_log_time_source_uses_the_recorder_clock_for_every_role(tmp_path: Path) -> None:
    log = sample_log(tmp_path, "mcap", SPEC, edit=_sim_clock())
    mapping = dataclasses.replace(load_mapping(), time_source="log")
    (summary,) = convert([log], tmp_path / "out", mapping=mapping).summaries
    assert set(summary.clock_by_role.values()) == {"log"} and summary.clock_notes == []
    assert summary.episode_start_ns[0] >= T0_NS


def test_all_zero_header_stamps_fall_back_to_log_time_with_a_note(tmp_path: Path) -> None:
    def zero_odom(topic: str, log_time_ns: int, message: object) -> object:
        return _restamp(message, lambda t: 0) if topic == "/odom" else message

    log = sample_log(tmp_path, "mcap", SPEC, edit=zero_odom)
    (summary,) = convert([log], tmp_path / "out").summaries
    assert summary.clock_by_role["odometry"] == "log" and summary.clock_by_role["imu"] == "header"
    (note,) = [n for n in summary.clock_notes if "/odom" in n]
    assert "zero" in note and "log time" in note
    assert summary.frames > 0


def test_a_drifting_sim_clock_is_refused_naming_the_fix(tmp_path: Path) -> None:
    log = sample_log(tmp_path, "mcap", SampleLogSpec(duration_s=3.0), edit=_sim_clock(rate=0.25))
    with pytest.raises(ConfigError) as err:
        convert([log], tmp_path / "out")
    message = str(err.value)
    assert str(log) in message and "/cmd_vel" in message and "--time-source log" in message
    assert not (tmp_path / "out").exists()


def _times(n: int, offset_ns: int, hz: float = 10.0, header: bool = True, topic: str = "/t") -> RoleTimes:
    stamps = np.arange(n, dtype=np.int64) * int(NS / hz) + 5 * NS
    return RoleTimes(topic, stamps + offset_ns + LOG_LATENCY_NS, stamps if header else None)


def test_agreeing_clocks_leave_headerless_topics_on_log_time() -> None:
    choice = choose_clocks({"odometry": _times(20, 0), "command": _times(5, 0, header=False)}, "header", "log")
    assert choice.clock_by_role == {"odometry": "header", "command": "log"} and choice.notes == ()
    np.testing.assert_array_equal(choice.times_ns["command"], _times(5, 0, header=False).log_ns)


def test_a_topic_stamped_on_a_clock_of_its_own_uses_log_time() -> None:
    roles = {"odometry": _times(20, 0, topic="/odom"), "imu": _times(40, 0, topic="/imu"),
             "goal": _times(10, -1000 * NS, topic="/goal")}
    choice = choose_clocks(roles, "header", "log")
    assert choice.clock_by_role == {"odometry": "header", "imu": "header", "goal": "log"}
    (note,) = choice.notes
    assert "/goal" in note


def test_some_zero_stamps_are_filled_from_log_time_on_the_header_clock() -> None:
    odom = _times(20, 3600 * NS)
    header = odom.header_ns.copy()
    header[[3, 7]] = 0
    choice = choose_clocks({"odometry": RoleTimes("/odom", odom.log_ns, header)}, "header", "log")
    np.testing.assert_array_equal(choice.times_ns["odometry"], odom.header_ns)
    assert "2 of 20" in choice.notes[0]
