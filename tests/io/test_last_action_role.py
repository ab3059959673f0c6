"""The `last_action` role: the locomotion policy's previous output from a Float32/Float64MultiArray or JointState.

The logs are the sample log plus a second MCAP in the same folder (one log of split files, merged in time
order) holding the policy output, both written with travdata's log writer; the conversion uses a --mapping
file that enables the role, and the dataset read back with LeRobot holds the published values at the frames.
"""

from __future__ import annotations

import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from convert_helpers import column, convert, frame_times_s, load

from travdata.errors import ConfigError, CorruptLogError
from travdata.io import features as F
from travdata.io.convert.mapping import GO1, load_mapping
from travdata.io.convert.sample_log import LOG_LATENCY_NS, T0_NS, SampleLogSpec, write_sample_log
from travdata.io.decode import ROLES, DecodeError, decode_joint_state_action, decode_multi_array_action, decoder_for
from travdata.io.logs.log_writer import LogWriter

SPEC = SampleLogSpec(duration_s=1.6, width=32, height=16)
ACTION_HZ = 50.0
ACTION_NAMES = ("FL_hip", "FL_thigh", "FL_calf", "FR_hip")
TOPIC = "/policy/last_action"
MULTI_ARRAY = {"std_msgs/msg/Float32MultiArray", "std_msgs/msg/Float64MultiArray"}


def action(k: np.ndarray) -> np.ndarray:
    """(N, 4) the k-th published action: a distinct, float32-exact value per message and component."""
    k = np.asarray(k, dtype=np.float64)
    return 0.25 * k[..., None] + np.array([0.0, 0.5, -1.0, 2.0])


def _write_actions(path: Path, msgtype: str, duration_s: float, bad_at: int | None = None) -> Path:
    """An MCAP of `msgtype` messages at ACTION_HZ on TOPIC, timed like the sample log (log = stamp + latency)."""
    with LogWriter(path, "mcap") as w:
        ts = w.typestore.types
        for k in range(int(duration_s * ACTION_HZ)):
            stamp = T0_NS + round(k * 1e9 / ACTION_HZ)
            values = action(np.array(k))
            if k == bad_at:
                values[2] = np.nan
            if msgtype in MULTI_ARRAY:
                dtype = np.float32 if "Float32" in msgtype else np.float64
                layout = ts["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
                msg = ts[msgtype](layout=layout, data=values.astype(dtype))
            else:
                msg = ts[msgtype](header=w.header(stamp, "base"), name=list(ACTION_NAMES), position=values,
                                  velocity=np.zeros(0), effort=np.zeros(0))
            w.write(TOPIC, msgtype, stamp + LOG_LATENCY_NS, msg)
    return path


def _mapping_file(tmp: Path) -> Path:
    path = tmp / "mapping.yaml"
    path.write_text(f"roles:\n  last_action: {{topics: [{TOPIC}], max_staleness_s: 0.1}}\n")
    return path


def _log_folder(tmp: Path, msgtype: str, bad_at: int | None = None) -> Path:
    folder = tmp / "run"
    write_sample_log(folder / "robot.mcap", "mcap", SPEC)
    _write_actions(folder / "policy.mcap", msgtype, SPEC.duration_s, bad_at)
    return folder


# --- decoders ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("msgtype", [*sorted(MULTI_ARRAY), "sensor_msgs/msg/JointState"])
@pytest.mark.parametrize("ros1_spelling", [False, True], ids=["pkg/msg/Type", "pkg/Type"])
def test_the_role_decodes_each_supported_type(msgtype: str, ros1_spelling: bool) -> None:
    want = decode_multi_array_action if msgtype in MULTI_ARRAY else decode_joint_state_action
    assert decoder_for("last_action", msgtype.replace("/msg/", "/") if ros1_spelling else msgtype) is want


def test_a_multi_array_honours_its_data_offset() -> None:
    msg = SimpleNamespace(layout=SimpleNamespace(dim=[], data_offset=1), data=np.array([9.0, 1.0, 2.0], np.float32))
    sample = decode_multi_array_action(msg)
    assert sample.stamp_ns is None and sample.names == ()
    np.testing.assert_array_equal(sample.values, [1.0, 2.0])


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_a_non_finite_multi_array_value_is_refused(bad: float) -> None:
    msg = SimpleNamespace(layout=SimpleNamespace(dim=[], data_offset=0), data=np.array([0.0, bad, 1.0]))
    with pytest.raises(DecodeError, match=r"MultiArray data has non-finite values: 1="):
        decode_multi_array_action(msg)


def test_a_joint_state_action_names_the_non_finite_joint() -> None:
    header = SimpleNamespace(stamp=SimpleNamespace(sec=1, nanosec=5))
    msg = SimpleNamespace(header=header, name=["a", "b"], position=[0.0, np.nan], velocity=[], effort=[])
    with pytest.raises(DecodeError, match=r"position \(the last action\) has non-finite values: b=nan"):
        decode_joint_state_action(msg)


def test_a_joint_state_action_needs_one_position_per_name() -> None:
    header = SimpleNamespace(stamp=SimpleNamespace(sec=1, nanosec=5))
    msg = SimpleNamespace(header=header, name=["a", "b"], position=[0.0], velocity=[], effort=[])
    with pytest.raises(DecodeError, match="1 values for 2 joint names"):
        decode_joint_state_action(msg)


# --- mapping ----------------------------------------------------------------------------------------------


def test_the_role_is_in_the_role_table_and_holds() -> None:
    assert "last_action" in ROLES
    assert ROLES["last_action"].interpolation == "hold"
    assert ROLES["last_action"].feature_keys == (F.LOCO_LAST_ACTION,)


def test_the_go1_preset_leaves_the_role_out() -> None:
    assert "last_action" not in GO1.active_roles()


def test_a_mapping_file_naming_a_topic_enables_the_role(tmp_path: Path) -> None:
    mapping = load_mapping(path=_mapping_file(tmp_path))
    role = mapping.active_roles()["last_action"]
    assert role.topics == (TOPIC,) and role.max_staleness_s == 0.1 and not role.required
    assert mapping.to_dict()["roles"]["last_action"]["interpolation"] == "hold"


def test_a_mapping_file_enabling_the_role_without_a_topic_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "mapping.yaml"
    path.write_text("roles:\n  last_action: {max_staleness_s: 0.2}\n")
    with pytest.raises(ConfigError, match=r"mapping.yaml.*role 'last_action' is enabled but names no topics"):
        load_mapping(path=path)


# --- conversion -------------------------------------------------------------------------------------------


@pytest.fixture(scope="module", params=["std_msgs/msg/Float32MultiArray", "sensor_msgs/msg/JointState"],
                ids=["Float32MultiArray", "JointState"])
def converted(request, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("last_action")
    folder = _log_folder(tmp, request.param)
    out = tmp / "ds"
    convert([folder], out, mapping=load_mapping(path=_mapping_file(tmp)))
    return request.param, out, load(out)


def test_the_feature_holds_the_published_values_at_the_frames(converted) -> None:
    msgtype, out, dataset = converted
    t = frame_times_s(out, dataset)  # seconds since the first stamp, on the header clock
    # The latest message at or before each frame: a JointState by its stamp; a MultiArray (no header) by its log
    # time, which is the stamp plus the recorder's latency. 10 us absorbs LeRobot's float32 timestamps.
    delay_s = LOG_LATENCY_NS / 1e9 if msgtype in MULTI_ARRAY else 0.0
    k = np.floor((t - delay_s + 1e-5) * ACTION_HZ)
    np.testing.assert_array_equal(column(dataset, F.LOCO_LAST_ACTION), action(k))


def test_the_feature_names_the_components_when_the_message_does(converted) -> None:
    msgtype, _out, dataset = converted
    names = dataset.meta.features[F.LOCO_LAST_ACTION]["names"]
    assert names == ([f"action_{i}" for i in range(4)] if msgtype in MULTI_ARRAY else list(ACTION_NAMES))


def test_observation_state_ends_with_the_last_action(converted) -> None:
    _msgtype, _out, dataset = converted
    names = dataset.meta.features[F.STATE]["names"]
    last = dataset.meta.features[F.LOCO_LAST_ACTION]["names"]
    assert names[-4:] == [f"{F.LOCO_LAST_ACTION}.{n}" for n in last]
    np.testing.assert_array_equal(column(dataset, F.STATE)[:, -4:], column(dataset, F.LOCO_LAST_ACTION))


def test_a_non_finite_action_in_the_log_is_refused_naming_topic_and_time(tmp_path: Path) -> None:
    folder = _log_folder(tmp_path, "std_msgs/msg/Float32MultiArray", bad_at=30)
    out = tmp_path / "ds"
    with pytest.raises(CorruptLogError, match=rf"policy.mcap: topic {TOPIC} at .*non-finite values: 2=nan"):
        convert([folder], out, mapping=load_mapping(path=_mapping_file(tmp_path)))
    assert not out.exists()


def test_an_action_that_changes_length_is_refused(tmp_path: Path) -> None:
    folder = tmp_path / "run"
    write_sample_log(folder / "robot.mcap", "mcap", SPEC)
    with LogWriter(folder / "policy.mcap", "mcap") as w:
        ts = w.typestore.types
        layout = ts["std_msgs/msg/MultiArrayLayout"](dim=[], data_offset=0)
        for k, size in enumerate((4, 4, 3)):
            msg = ts["std_msgs/msg/Float32MultiArray"](layout=layout, data=np.zeros(size, np.float32))
            w.write(TOPIC, "std_msgs/msg/Float32MultiArray", T0_NS + k * 20_000_000, msg)
    with pytest.raises(CorruptLogError, match=r"the last action has 3 values but the first message .* had 4"):
        convert([folder], tmp_path / "ds", mapping=load_mapping(path=_mapping_file(tmp_path)))


def test_the_cli_converts_with_the_mapping_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from travdata.cli.app import main

    folder = _log_folder(tmp_path, "std_msgs/msg/Float64MultiArray")
    out = tmp_path / "ds"
    monkeypatch.setattr(sys, "argv", ["travdata", "convert", "logs", str(folder), "--out", str(out),
                                      "--mapping", str(_mapping_file(tmp_path))])
    with pytest.raises(SystemExit) as info:
        main()
    assert info.value.code in (0, None)
    dataset = load(out)
    k = np.floor((frame_times_s(out, dataset) - LOG_LATENCY_NS / 1e9 + 1e-5) * ACTION_HZ)
    np.testing.assert_array_equal(column(dataset, F.LOCO_LAST_ACTION), action(k))
