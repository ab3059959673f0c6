"""Critic input specs: blocks (select, permute by name, constants, previous frame, clip), files and presets."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from travdata.schemas import load_schema

from travdata.errors import ConfigError, FeatureSpecError
from travdata.io import features as F
from travdata.io.critic_obs import CriticInputEntry, CriticInputSpec, default_critic_spec
from travdata.label.critic_import import nominal_observation
from travdata.label.critic_spec import bind_to_features, load_critic_spec, preset_names, spec_document
from travdata.label.estimator_file import load_estimator
from travdata.label.estimators import AtLeast, check_features, spec_requirements

SDK_ORDER = [f"{leg}_{p}_joint" for leg in ("FR", "FL", "RR", "RL") for p in ("hip", "thigh", "calf")]
LG_ORDER = [f"{leg}_{p}_joint" for leg in ("FL", "FR", "RL", "RR") for p in ("hip", "thigh", "calf")]


def _spec(*blocks: dict) -> CriticInputSpec:
    return CriticInputSpec.from_list(list(blocks))


def test_select_by_index_and_a_constant_build_legged_gyms_base_velocity() -> None:
    spec = _spec({"feature": F.VELOCITY, "select": [0, 1], "scale": [2.0]}, {"constant": [0.0]})
    vel = np.array([[0.3, -0.1, 0.7], [0.5, 0.2, -0.4]])
    np.testing.assert_allclose(spec.build({F.VELOCITY: vel}), [[0.6, -0.2, 0.0], [1.0, 0.4, 0.0]], rtol=1e-6)


def test_select_by_name_puts_joints_in_the_critics_order() -> None:
    spec = _spec({"feature": F.JOINT_POSITION, "select": LG_ORDER})
    pos = np.arange(24, dtype=float).reshape(2, 12)  # column j holds j (+12 in row 1), in SDK order
    got = spec.build({F.JOINT_POSITION: pos}, names={F.JOINT_POSITION: SDK_ORDER})
    np.testing.assert_array_equal(got[0], [SDK_ORDER.index(n) for n in LG_ORDER])


@pytest.mark.parametrize("names", [{"motors": SDK_ORDER}, SDK_ORDER])
def test_names_are_read_from_a_list_or_lerobots_dict_form(names) -> None:
    spec = _spec({"feature": F.JOINT_POSITION, "select": ["FL_hip_joint"]})
    got = spec.build({F.JOINT_POSITION: np.arange(12.0)[None]}, names={F.JOINT_POSITION: names})
    assert got[0, 0] == SDK_ORDER.index("FL_hip_joint")


def test_a_name_the_dataset_lacks_is_named_with_the_ones_it_has() -> None:
    spec = _spec({"feature": F.JOINT_POSITION, "select": ["FL_hip", "FR_hip"]})
    with pytest.raises(FeatureSpecError, match=r"no component named FL_hip, FR_hip \(it has FR_hip_joint"):
        spec.bind({F.JOINT_POSITION: SDK_ORDER})


PLACEHOLDERS = [f"action_{i}" for i in range(12)]
"""The names the converter gives a Float32MultiArray's components."""


@pytest.mark.parametrize("names", [None, PLACEHOLDERS])
@pytest.mark.parametrize(("unnamed", "works"), [("error", False), ("in_order", True)])
def test_by_name_select_on_an_unnamed_feature_is_refused_unless_in_order(unnamed, works, names) -> None:
    spec = _spec({"feature": F.LOCO_LAST_ACTION, "select": LG_ORDER, "unnamed": unnamed})
    cols = {F.LOCO_LAST_ACTION: np.arange(12.0)[None]}
    if works:
        np.testing.assert_array_equal(spec.build(cols, names={F.LOCO_LAST_ACTION: names})[0], np.arange(12.0))
    else:
        with pytest.raises(FeatureSpecError, match=r"no names; select them by index|no component named FL_hip_joint"):
            spec.build(cols, names={F.LOCO_LAST_ACTION: names})


def test_in_order_still_refuses_a_feature_with_some_of_the_names() -> None:
    spec = _spec({"feature": F.LOCO_LAST_ACTION, "select": LG_ORDER, "unnamed": "in_order"})
    partial = [*SDK_ORDER[:6], *PLACEHOLDERS[6:]]
    with pytest.raises(FeatureSpecError, match="no component named RL_hip_joint"):
        spec.bind({F.LOCO_LAST_ACTION: partial})


def test_a_by_name_spec_without_names_refuses_to_build() -> None:
    spec = _spec({"feature": F.JOINT_POSITION, "select": LG_ORDER})
    with pytest.raises(FeatureSpecError, match="selects components by name, but no feature names were given"):
        spec.build({F.JOINT_POSITION: np.zeros((1, 12))})


def test_previous_is_the_frame_before_in_the_same_episode_and_zero_at_an_episode_start() -> None:
    spec = _spec({"feature": F.ACTION, "size": 3, "previous": True})
    cmd = np.arange(15.0).reshape(5, 3)
    got = spec.build({F.ACTION: cmd}, episode=np.array([0, 0, 0, 1, 1]))
    np.testing.assert_array_equal(got, [np.zeros(3), cmd[0], cmd[1], np.zeros(3), cmd[3]])


def test_clip_bounds_the_scaled_values() -> None:
    spec = _spec({"feature": F.JOINT_VELOCITY, "size": 2, "scale": [10.0], "clip": 5.0})
    np.testing.assert_array_equal(spec.build({F.JOINT_VELOCITY: np.array([[0.2, -3.0]])}), [[2.0, -5.0]])


def test_projected_gravity_with_select_reads_a_w_first_quaternion() -> None:
    spec = _spec({"feature": F.IMU_ORIENTATION, "transform": "projected_gravity", "select": [1, 2, 3, 0]})
    half = np.sqrt(0.5)  # stored w, x, y, z: rolled 90 degrees about x, gravity lies along the body's -y
    got = spec.build({F.IMU_ORIENTATION: np.array([[half, half, 0.0, 0.0]])})
    np.testing.assert_allclose(got, [[0.0, -1.0, 0.0]], atol=1e-6)


@pytest.mark.parametrize(
    ("block", "message"),
    [
        ({"feature": F.VELOCITY, "select": [0, 1], "size": 3}, "select picks 2 components but"),
        ({"feature": F.VELOCITY, "select": [0, "vy"]}, "mixes indices and names"),
        ({"feature": F.VELOCITY, "select": [1, 1]}, "lists a component twice"),
        ({"constant": [0.0, 1.0], "size": 3}, "2 constant values but size 3"),
        ({"feature": F.ACTION, "constant": [0.0]}, "not both"),
        ({"feature": F.ACTION}, "give `size`"),
        ({"feature": F.ACTION, "size": 3, "clip": -1.0}, "clip must be a finite number > 0"),
    ],
)
def test_contradictory_blocks_are_refused(block, message) -> None:
    with pytest.raises(FeatureSpecError, match=message):
        _spec(block)


def test_index_select_requires_at_least_that_many_values_and_names_are_checked_against_the_data() -> None:
    spec = _spec({"feature": F.VELOCITY, "select": [0, 1]}, {"feature": F.JOINT_POSITION, "select": LG_ORDER})
    req = spec_requirements(spec)
    assert req == {F.VELOCITY: AtLeast(2), F.JOINT_POSITION: AtLeast(12)}
    check_features(req, {F.VELOCITY: (3,), F.JOINT_POSITION: (12,)}, "dataset X")
    with pytest.raises(FeatureSpecError, match=r"'observation.velocity': expected at least 2 values per frame"):
        check_features(req, {F.VELOCITY: (1,), F.JOINT_POSITION: (12,)}, "dataset X")


def test_the_builtin_header_is_unchanged_by_the_new_block_fields() -> None:
    builtin = load_estimator("builtin").estimator.critic_input
    assert builtin == default_critic_spec([-o for o in builtin.entries[3].offset])
    assert all(set(d) == {"feature", "transform", "size", "offset", "scale"} for d in builtin.to_list())


@pytest.mark.parametrize(("suffix", "dump"), [(".yaml", yaml.safe_dump), (".json", json.dumps)])
def test_a_spec_round_trips_through_a_yaml_or_json_file(tmp_path: Path, suffix, dump) -> None:
    spec = _spec({"feature": F.VELOCITY, "select": [0, 1], "scale": [2.0]}, {"constant": [0.0]},
                 {"feature": F.ACTION, "size": 3, "previous": True, "clip": 100.0},
                 {"feature": F.LOCO_LAST_ACTION, "select": LG_ORDER, "unnamed": "in_order"})
    path = tmp_path / f"mine{suffix}"
    path.write_text(dump(spec_document(spec, "mine")))
    loaded = load_critic_spec(path)
    assert loaded.spec == spec and loaded.name == "mine" and loaded.source == str(path)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("format: travdata.critic_input_spec\nblocks: [{feature: action, size: 3, scael: [1]}]\n", "scael"),
        ("format: travdata.critic_input_spec\nblocks: [{feature: action, select: [0, 1], size: 3}]\n", "block 0"),
        ("format: travdata.critic_input_spec\nblocks: []\n", "should be non-empty"),
        ("blocks: [{feature: action, size: 3}]\n", "'format' is a required property"),
    ],
)
def test_a_bad_spec_file_is_one_config_error_naming_the_file(tmp_path: Path, text, message) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError, match=message) as info:
        load_critic_spec(path)
    assert str(path) in str(info.value) and "\n" not in str(info.value)


def test_an_unknown_preset_lists_the_presets() -> None:
    with pytest.raises(ConfigError, match=r"no critic input spec preset named 'legged_gym-a2'.*legged_gym-go1"):
        load_critic_spec("legged_gym-a2")


def test_the_go1_preset_is_legged_gyms_48_value_layout() -> None:
    assert "legged_gym-go1" in preset_names()
    spec = load_critic_spec("legged_gym-go1").spec
    assert [e.size for e in spec.entries] == [2, 1, 3, 3, 3, 12, 12, 12]
    joints = spec.entries[5]
    assert list(joints.select) == LG_ORDER
    defaults = dict(zip(LG_ORDER, (-o for o in joints.offset), strict=True))
    assert defaults["FL_hip_joint"] == 0.1 and defaults["RR_hip_joint"] == -0.1
    assert defaults["FR_thigh_joint"] == 0.8 and defaults["RL_thigh_joint"] == 1.0 and defaults["RL_calf_joint"] == -1.5
    assert spec.entries[6].scale == (0.05,) and spec.entries[4].scale == (2.0, 2.0, 0.25)


def test_nominal_observation_is_the_default_pose_walking_as_commanded() -> None:
    spec = load_critic_spec("legged_gym-go1").spec
    obs = nominal_observation(spec, np.array([[0.5, -0.2, 0.3]]))[0]
    np.testing.assert_allclose(obs[:12], [1.0, -0.4, 0.0, 0.0, 0.0, 0.075, 0.0, 0.0, -1.0, 1.0, -0.4, 0.075])
    np.testing.assert_allclose(obs[12:], 0.0, atol=1e-7)


def test_spec_file_blocks_and_estimator_header_entries_share_one_definition() -> None:
    block = load_schema("critic_input_spec")["$defs"]["block"]
    entry = load_schema("estimator")["properties"]["critic_input"]["items"]
    assert {k: v for k, v in entry.items() if k != "required"} == {k: v for k, v in block.items() if k != "required"}
    assert entry["required"] == ["size"]


def test_a_header_with_the_preset_validates_against_the_estimator_schema() -> None:
    from travdata.schemas import validate

    head = json.loads(json.dumps(load_estimator("builtin").estimator.header()))
    head["critic_input"] = load_critic_spec("legged_gym-go1").spec.to_list()
    validate(head, "estimator", "header")
    assert CriticInputSpec.from_list(head["critic_input"]).size == 48
    head["critic_input"][1]["feature"] = F.ACTION  # a constant block that also reads a feature
    with pytest.raises(ConfigError, match="critic_input/1"):
        validate(head, "estimator", "header")


def test_entries_from_python_keep_the_old_positional_form() -> None:
    entry = CriticInputEntry(F.IMU_ANGULAR_VELOCITY, size=3, scale=(0.25,))
    assert entry.to_dict() == {"feature": F.IMU_ANGULAR_VELOCITY, "transform": "identity", "size": 3, "offset": [],
                               "scale": [0.25]}


def test_last_action_from_a_joint_state_is_put_in_the_critics_order_by_name() -> None:
    spec = load_critic_spec("legged_gym-go1").spec
    last = spec.entries[-1]
    assert last.feature == F.LOCO_LAST_ACTION and last.unnamed == "in_order"
    cols = {F.LOCO_LAST_ACTION: np.arange(12.0)[None]}
    got = CriticInputSpec((last,)).build(cols, names={F.LOCO_LAST_ACTION: SDK_ORDER})
    np.testing.assert_array_equal(got[0], [SDK_ORDER.index(n) for n in LG_ORDER])


def test_binding_to_a_feature_table_reports_every_problem_before_any_data_is_read() -> None:
    spec = load_critic_spec("legged_gym-go1").spec
    joints = {"shape": [12], "names": SDK_ORDER}
    table = {F.VELOCITY: {"shape": [3]}, F.ACTION: {"shape": [3]}, F.IMU_ORIENTATION: {"shape": [4]},
             F.JOINT_POSITION: joints, F.JOINT_VELOCITY: joints, F.LOCO_LAST_ACTION: {"shape": [12], "names": None}}
    with pytest.raises(FeatureSpecError, match=r"missing feature 'observation\.imu\.angular_velocity'"):
        bind_to_features(spec, table, "the simulator's columns")
    table[F.IMU_ANGULAR_VELOCITY] = {"shape": [3]}
    bound = bind_to_features(spec, table, "the simulator's columns")
    assert not bound.needs_names and list(bound.entries[5].select) == [SDK_ORDER.index(n) for n in LG_ORDER]
    table[F.JOINT_VELOCITY] = {"shape": [12], "names": [n.replace("calf", "knee") for n in SDK_ORDER]}
    with pytest.raises(FeatureSpecError, match=r"the simulator's columns: critic input block 6 .* FL_calf_joint"):
        bind_to_features(spec, table, "the simulator's columns")
