"""Topic mapping files: validated against their schema, merged over the preset."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import pytest
import yaml
from convert_helpers import convert, sample_log

from travdata.errors import ConfigError
from travdata.io.convert.mapping import GO1, load_mapping
from travdata.io.convert.sample_log import SampleLogSpec


def write_yaml(path: Path, data: dict) -> Path:
    path.write_text(yaml.safe_dump(data))
    return path


def test_preset_is_the_default() -> None:
    assert load_mapping() is GO1


@pytest.mark.parametrize(
    ("data", "problem"),
    [
        ({"roles": {"odometry": {"topic": "/odom"}}}, "topic"),
        ({"roles": {"lidar": {"topics": ["/scan"]}}}, "lidar"),
        ({"time_source": "wall"}, "wall"),
        ({"gap_s": -1}, "gap_s"),
        ({"roles": {"odometry": {"topics": ["odom_without_slash"]}}}, "odom_without_slash"),
        ({"roles": {"last_action": {"topic": "/policy/action"}}}, "topic"),
        ({"roles": {"last_action": {"max_staleness_s": 0.2}}}, "role 'last_action' is enabled but names no topics"),
    ],
)
def test_invalid_mapping_files_are_refused_with_the_problem(tmp_path: Path, data: dict, problem: str) -> None:
    path = write_yaml(tmp_path / "bad.yaml", data)
    with pytest.raises(ConfigError) as err:
        load_mapping(path=path)
    assert str(path) in str(err.value) and problem in str(err.value)


def test_mapping_renames_topics(tmp_path: Path) -> None:
    from travdata.io.convert.sample_log import write_sample_log

    log = write_sample_log(tmp_path / "other_robot.mcap", "mcap", SampleLogSpec(duration_s=2.0),
                           rename={"/odom": "/robot/odometry", "/cmd_vel": "/teleop/cmd_vel"})
    mapping_file = write_yaml(tmp_path / "m.yaml", {"roles": {
        "odometry": {"topics": ["/robot/odometry"]}, "command": {"topics": ["/teleop/cmd_vel"]}}})
    result = convert([log], tmp_path / "out", mapping=load_mapping(path=mapping_file))
    assert result.summaries[0].topics["odometry"] == "/robot/odometry"
    assert result.summaries[0].frames > 0


def test_disabled_role_is_left_out(tmp_path: Path) -> None:
    log = sample_log(tmp_path, "mcap", SampleLogSpec(duration_s=2.0))
    mapping_file = write_yaml(tmp_path / "m.yaml", {"roles": {"imu": {"enabled": False}}})
    result = convert([log], tmp_path / "out", mapping=load_mapping(path=mapping_file))
    assert not any(f.startswith("observation.imu") for f in result.summaries[0].features)


@pytest.mark.parametrize(
    ("changes", "problem"),
    [
        ({"gap_s": float("nan")}, "gap_s"),
        ({"gap_s": float("inf")}, "gap_s"),
        ({"gap_s": 0.0}, "gap_s"),
        ({"min_episode_frames": 0}, "min_episode_frames"),
        ({"time_source": "wall"}, "time_source"),
        ({"roles": {**GO1.roles, "imu": replace(GO1.roles["imu"], max_staleness_s=float("nan"))}}, "'imu'"),
        ({"roles": {**GO1.roles, "imu": replace(GO1.roles["imu"], max_staleness_s=-0.1)}}, "'imu'"),
        ({"roles": {**GO1.roles, "goal": replace(GO1.roles["goal"], topics=("/odom",))}}, "odometry, goal"),
    ],
)
def test_mappings_built_in_code_are_checked_too(changes: dict, problem: str) -> None:
    with pytest.raises(ConfigError, match="mapping go1") as err:
        replace(GO1, **changes)
    assert problem in str(err.value)


def test_a_topic_may_repeat_in_a_disabled_role() -> None:
    roles = {**GO1.roles, "goal": replace(GO1.roles["goal"], topics=("/odom",), enabled=False)}
    assert replace(GO1, roles=roles).active_roles().keys() == GO1.active_roles().keys() - {"goal"}


def test_one_topic_in_two_roles_names_the_file_and_both_roles(tmp_path: Path) -> None:
    path = write_yaml(tmp_path / "m.yaml", {"roles": {"imu": {"topics": ["/joint_states"]}}})
    with pytest.raises(ConfigError) as err:
        load_mapping(path=path)
    assert str(path) in str(err.value) and "/joint_states is mapped to roles imu, joints" in str(err.value)


def test_the_last_action_cannot_share_the_joint_states_topic(tmp_path: Path) -> None:
    path = write_yaml(tmp_path / "m.yaml", {"roles": {"last_action": {"topics": ["/joint_states"]}}})
    with pytest.raises(ConfigError, match="/joint_states is mapped to roles joints, last_action"):
        load_mapping(path=path)


def test_a_null_staleness_means_no_limit(tmp_path: Path) -> None:
    path = write_yaml(tmp_path / "m.yaml", {"roles": {"imu": {"max_staleness_s": None}}})
    assert load_mapping(path=path).roles["imu"].max_staleness_s is None
