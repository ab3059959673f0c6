"""Topic mapping files: validated against their schema, merged over the preset."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml
from convert_helpers import convert, sample_log

from travdata.errors import ConfigError
from travdata.io.mapping import GO1, load_mapping
from travdata.io.sample_log import SampleLogSpec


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
    ],
)
def test_invalid_mapping_files_are_refused_with_the_problem(tmp_path: Path, data: dict, problem: str) -> None:
    path = write_yaml(tmp_path / "bad.yaml", data)
    with pytest.raises(ConfigError) as err:
        load_mapping(path=path)
    assert str(path) in str(err.value) and problem in str(err.value)


def test_mapping_renames_topics(tmp_path: Path) -> None:
    from travdata.io.sample_log import write_sample_log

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
