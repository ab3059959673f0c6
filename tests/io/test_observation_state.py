"""observation.state: one float32 vector of the proprioception a dataset has, in a fixed, recorded layout.

Checked on converted sample logs read back with LeRobot: the vector equals the named features concatenated in
the documented order, its names and layout are in meta/info.json and meta/travdata.json, its statistics exist,
LeRobot's policy-feature mapping sees it as the state, roles left out shrink it, and a log with none of its
sources has no observation.state.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from convert_helpers import column, convert, load, sample_log

from travdata.io import features as F
from travdata.io.convert.convert_many import read_provenance
from travdata.io.convert.dataset_features import STATE_LAYOUT_INFO
from travdata.io.convert.mapping import load_mapping
from travdata.io.convert.sample_log import JOINT_NAMES, SampleLogSpec

SPEC = SampleLogSpec(duration_s=1.4, width=32, height=16)
FULL_ORDER = [F.VELOCITY, F.IMU_ANGULAR_VELOCITY, F.IMU_LINEAR_ACCELERATION, F.IMU_ORIENTATION, F.JOINT_POSITION,
              F.JOINT_VELOCITY]
"""The go1 preset's sources in the documented order (no last action: the preset has no such topic)."""


def _mapping(tmp: Path, roles: str):
    path = tmp / "mapping.yaml"
    path.write_text(f"roles:\n{roles}")
    return load_mapping(path=path)


@pytest.fixture(scope="module")
def full(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("state_full")
    out = tmp / "ds"
    convert([sample_log(tmp, "mcap", SPEC)], out)
    return out, load(out)


def test_the_state_is_the_named_features_in_the_documented_order(full) -> None:
    _out, dataset = full
    state = column(dataset, F.STATE)
    expected = np.concatenate([column(dataset, key) for key in FULL_ORDER], axis=1)
    assert state.shape == (len(dataset), 3 + 3 + 3 + 4 + 12 + 12)
    np.testing.assert_array_equal(state, expected)
    assert dataset.meta.features[F.STATE]["dtype"] == "float32"


def test_the_names_list_each_component(full) -> None:
    _out, dataset = full
    names = dataset.meta.features[F.STATE]["names"]
    assert names[:3] == ["observation.velocity.vx", "observation.velocity.vy", "observation.velocity.yaw_rate"]
    assert names[9:13] == [f"observation.imu.orientation.{c}" for c in "xyzw"]
    assert names[13:25] == [f"observation.joints.position.{j}" for j in JOINT_NAMES]
    assert names[25:] == [f"observation.joints.velocity.{j}" for j in JOINT_NAMES]


def test_the_layout_is_recorded_in_info_and_provenance(full) -> None:
    out, dataset = full
    layout = {F.VELOCITY: [0, 3], F.IMU_ANGULAR_VELOCITY: [3, 6], F.IMU_LINEAR_ACCELERATION: [6, 9],
              F.IMU_ORIENTATION: [9, 13], F.JOINT_POSITION: [13, 25], F.JOINT_VELOCITY: [25, 37]}
    assert dataset.meta.features[F.STATE]["info"][STATE_LAYOUT_INFO] == layout
    meta = read_provenance(out)
    assert meta["state"] == {"feature": F.STATE, "layout": layout}
    assert meta["logs"][0]["state_layout"] == layout
    assert meta["logs"][0]["state_filled_frames"] == {}
    state = column(dataset, F.STATE)
    for source, (a, b) in layout.items():  # the slices select the named features
        np.testing.assert_array_equal(state[:, a:b], column(dataset, source))


def test_lerobot_sees_it_as_the_state_with_stats(full) -> None:
    from lerobot.configs.types import FeatureType
    from lerobot.utils.feature_utils import dataset_to_policy_features

    _out, dataset = full
    policy = dataset_to_policy_features(dataset.meta.features)
    assert policy[F.STATE].type is FeatureType.STATE and policy[F.STATE].shape == (37,)
    stats = dataset.meta.stats[F.STATE]
    state = column(dataset, F.STATE)
    np.testing.assert_allclose(np.asarray(stats["mean"]).reshape(-1), state.mean(0), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(np.asarray(stats["max"]).reshape(-1), state.max(0), rtol=1e-6)
    assert tuple(dataset[0][F.STATE].shape) == (37,)


@pytest.mark.parametrize(("disabled", "sources"), [
    (("imu",), [F.VELOCITY, F.JOINT_POSITION, F.JOINT_VELOCITY]),
    (("imu", "joints"), [F.VELOCITY]),
], ids=["no-imu", "velocity-only"])
def test_roles_left_out_leave_the_state(tmp_path: Path, disabled: tuple[str, ...], sources: list[str]) -> None:
    mapping = _mapping(tmp_path, "".join(f"  {role}: {{enabled: false}}\n" for role in disabled))
    out = tmp_path / "ds"
    convert([sample_log(tmp_path, "mcap", SPEC)], out, mapping=mapping)
    dataset = load(out)
    np.testing.assert_array_equal(column(dataset, F.STATE),
                                  np.concatenate([column(dataset, key) for key in sources], axis=1))
    assert list(dataset.meta.features[F.STATE]["info"][STATE_LAYOUT_INFO]) == sources


def test_without_any_source_there_is_no_state(tmp_path: Path) -> None:
    mapping = _mapping(tmp_path, "".join(f"  {role}: {{enabled: false}}\n" for role in ("odometry", "imu", "joints")))
    out = tmp_path / "ds"
    convert([sample_log(tmp_path, "mcap", SPEC)], out, mapping=mapping)
    dataset = load(out)
    assert F.STATE not in dataset.meta.features and F.VELOCITY not in dataset.meta.features
    assert F.ACTION in dataset.meta.features
    assert read_provenance(out)["state"]["layout"] == {}


def test_a_source_not_provided_is_zero_in_the_state_and_counted(tmp_path: Path) -> None:
    def no_velocity(topic: str, _t: int, msg):
        if topic == "/joint_states":
            return replace(msg, velocity=np.full(len(msg.name), np.nan))  # "not measured", per sensors.py
        return msg

    out = tmp_path / "ds"
    convert([sample_log(tmp_path, "mcap", SPEC, edit=no_velocity)], out)
    dataset = load(out)
    assert np.isnan(column(dataset, F.JOINT_VELOCITY)).all()  # the named feature says so
    state = column(dataset, F.STATE)
    np.testing.assert_array_equal(state[:, 25:37], 0.0)
    np.testing.assert_array_equal(state[:, 13:25], column(dataset, F.JOINT_POSITION))
    assert np.isfinite(np.asarray(dataset.meta.stats[F.STATE]["std"])).all()
    assert read_provenance(out)["logs"][0]["state_filled_frames"] == {F.JOINT_VELOCITY: len(dataset)}
