"""Bad config files and option values: one line naming the file or option, exit 2, nothing written or touched.

Checked before any work starts: the mapping and options are refused even when the log would be refused too (the
log given here often does not exist), so the line names them and not the log.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from bad_input_helpers import assert_one_line_error, assert_usage_error, run_cli, tree_state

from travdata.io.convert.sample_log import SampleLogSpec, write_sample_log


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_sample_log(tmp_path_factory.mktemp("logs") / "run.mcap", "mcap", SampleLogSpec(duration_s=1.0))


MAPPINGS = {
    "yaml-syntax": (b"roles: {odometry: {topics: [/odom]\n", "line 2, column 1"),
    "binary": (b"\xff\xfe\x00\x01\x89PNG", "not UTF-8"),
    "gap-nan": (b"gap_s: .nan\n", "gap_s is nan"),
    "gap-inf": (b"gap_s: .inf\n", "gap_s is inf"),
    "gap-negative": (b"gap_s: -0.5\n", "gap_s"),
    "gap-zero": (b"gap_s: 0\n", "gap_s"),
    "staleness-nan": (b"roles: {imu: {max_staleness_s: .nan}}\n", "roles/imu/max_staleness_s is nan"),
    "staleness-negative": (b"roles: {imu: {max_staleness_s: -1}}\n", "max_staleness_s"),
    "min-frames-zero": (b"min_episode_frames: 0\n", "min_episode_frames"),
    "not-a-mapping": (b"- /odom\n- /cmd_vel\n", "not of type 'object'"),
    "unknown-key": (b"gap: 1.0\n", "'gap' was unexpected"),
    "one-topic-two-roles": (b"roles: {command: {topics: [/odom]}}\n",
                            "topic /odom is mapped to roles odometry, command"),
}


@pytest.mark.parametrize("case", sorted(MAPPINGS))
def test_bad_mapping_file_is_one_line_naming_it(tmp_path: Path, log: Path, capsys, monkeypatch, case: str) -> None:
    content, problem = MAPPINGS[case]
    mapping = tmp_path / "mapping.yaml"
    mapping.write_bytes(content)
    out = tmp_path / "ds"
    before = tree_state(tmp_path, log)
    outcome = run_cli(["convert", "logs", log, "--out", out, "--mapping", mapping], capsys, monkeypatch)
    assert_one_line_error(outcome, str(mapping), problem)
    assert tree_state(tmp_path, log) == before and not out.exists()


def test_mapping_is_checked_before_the_logs_are_opened(tmp_path: Path, capsys, monkeypatch) -> None:
    mapping = tmp_path / "mapping.yaml"
    mapping.write_bytes(b"gap_s: .nan\n")
    outcome = run_cli(["convert", "logs", tmp_path / "missing.mcap", "--out", tmp_path / "ds", "--mapping", mapping],
                      capsys, monkeypatch)
    assert_one_line_error(outcome, str(mapping))


def test_missing_mapping_file_is_one_line(tmp_path: Path, log: Path, capsys, monkeypatch) -> None:
    mapping = tmp_path / "nope.yaml"
    outcome = run_cli(["convert", "logs", log, "--out", tmp_path / "ds", "--mapping", mapping], capsys, monkeypatch)
    assert_one_line_error(outcome, str(mapping))
    assert not (tmp_path / "ds").exists()


BENCHMARK_CONFIGS = {
    "yaml-syntax": (b"online_steps: [1\n", "YAML error at line 2"),
    "binary": (b"\x00\xff\xfe", "not UTF-8"),
    "unknown-key": (b"online_stepz: 3\n", "'online_stepz' was unexpected"),
    "nan": (b"log_s: .nan\n", "log_s is nan"),
    "inf": (b"goal_timeout_s: .inf\n", "goal_timeout_s is inf"),
    "zero-budget": (b"online_steps: 0\n", "online_steps"),
    "float-for-a-count": (b"batch: 1.5\n", "batch"),
    "short-max-delta": (b"max_delta: [0.1]\n", "max_delta"),
    "image-size-mismatch": (b"image_size: 30\n", "image_size=30 must be a multiple of 8"),
}


@pytest.mark.parametrize("case", sorted(BENCHMARK_CONFIGS))
def test_bad_benchmark_config_is_one_line_naming_it(tmp_path: Path, capsys, monkeypatch, case: str) -> None:
    content, problem = BENCHMARK_CONFIGS[case]
    config = tmp_path / "bench.yaml"
    config.write_bytes(content)
    out = tmp_path / "bench"
    before = tree_state(tmp_path)
    outcome = run_cli(["benchmark", "methods", "--profile", "tiny", "--out", out, "--config", config],
                      capsys, monkeypatch)
    assert_one_line_error(outcome, str(config), problem)
    assert tree_state(tmp_path) == before and not out.exists()


@pytest.mark.parametrize(
    ("args", "fragments"),
    [
        (["--fps", "0"], ("--fps 0", "above 0")),
        (["--fps", "nan"], ("--fps nan", "finite")),
        (["--fps", "inf"], ("--fps inf", "finite")),
        (["--fps", "1000"], ("--fps 1000", "lower --fps")),
        (["--fps", "2.5"], ("--fps 2.5", "use 2 or 3")),
        (["--depth-max-m", "0"], ("--depth-max-m 0", "above 0")),
        (["--depth-max-m", "nan"], ("--depth-max-m nan", "finite")),
        (["--depth-max-m", "-1"], ("--depth-max-m -1", "above 0")),
    ],
)
def test_bad_convert_value_is_one_line_before_the_logs_are_opened(tmp_path: Path, capsys, monkeypatch,
                                                                  args: list[str], fragments: tuple[str, ...]) -> None:
    outcome = run_cli(["convert", "logs", tmp_path / "missing.mcap", "--out", tmp_path / "ds", *args],
                      capsys, monkeypatch)
    assert_one_line_error(outcome, *fragments)
    assert tree_state(tmp_path) == {str(tmp_path): None}


@pytest.mark.parametrize(
    ("args", "option"),
    [
        (["--workers", "0"], "--workers"),
        (["--executor", "nonsense"], "--executor"),
        (["--depth-format", "png"], "--depth-format"),
        (["--time-source", "wall"], "--time-source"),
        (["--preset", "spot"], "--preset"),
    ],
)
def test_bad_convert_choice_is_refused_before_any_work(tmp_path: Path, log: Path, capsys, monkeypatch,
                                                        args: list[str], option: str) -> None:
    before = tree_state(tmp_path, log)
    outcome = run_cli(["convert", "logs", log, "--out", tmp_path / "ds", *args], capsys, monkeypatch)
    assert_usage_error(outcome, option)
    assert tree_state(tmp_path, log) == before


@pytest.mark.parametrize(
    ("args", "fragment"),
    [
        (["--seconds", "-1"], "--seconds"),
        (["--seconds", "0"], "--seconds"),
        (["--seconds", "nan"], "--seconds"),
    ],
)
def test_bad_sample_log_duration_is_one_line(tmp_path: Path, capsys, monkeypatch, args: list[str],
                                             fragment: str) -> None:
    out = tmp_path / "s.mcap"
    outcome = run_cli(["convert", "sample-log", out, *args], capsys, monkeypatch)
    assert_one_line_error(outcome, fragment)
    assert tree_state(tmp_path) == {str(tmp_path): None}


@pytest.mark.parametrize(
    ("args", "option"),
    [(["--width", "0"], "--width"), (["--height", "-4"], "--height"), (["--format", "zip"], "--format")],
)
def test_bad_sample_log_option_is_a_usage_error(tmp_path: Path, capsys, monkeypatch, args: list[str],
                                                option: str) -> None:
    outcome = run_cli(["convert", "sample-log", tmp_path / "s.mcap", *args], capsys, monkeypatch)
    assert_usage_error(outcome, option)
    assert tree_state(tmp_path) == {str(tmp_path): None}


def test_sample_log_does_not_replace_a_file_unless_asked(tmp_path: Path, capsys, monkeypatch) -> None:
    out = tmp_path / "s.mcap"
    out.write_bytes(b"mine")
    outcome = run_cli(["convert", "sample-log", out, "--seconds", "1"], capsys, monkeypatch)
    assert_one_line_error(outcome, str(out), "--overwrite")
    assert out.read_bytes() == b"mine"


def test_sample_log_never_replaces_a_folder_that_is_not_a_rosbag2(tmp_path: Path, capsys, monkeypatch) -> None:
    out = tmp_path / "data"
    out.mkdir()
    (out / "precious.txt").write_text("keep me")
    before = tree_state(tmp_path)
    outcome = run_cli(["convert", "sample-log", out, "--format", "rosbag2", "--seconds", "1", "--overwrite"],
                      capsys, monkeypatch)
    assert_one_line_error(outcome, str(out), "not a rosbag2 log")
    assert tree_state(tmp_path) == before


@pytest.mark.parametrize(
    ("args", "option"),
    [(["--profile", "huge"], "--profile"), (["--study", "nope"], "--study"), (["--executor", "slurm"], "--executor"),
     (["--workers", "0"], "--workers")],
)
def test_bad_benchmark_choice_is_refused_before_any_work(tmp_path: Path, capsys, monkeypatch, args: list[str],
                                                          option: str) -> None:
    out = tmp_path / "bench"
    outcome = run_cli(["benchmark", "methods", "--out", out, *args], capsys, monkeypatch)
    assert_usage_error(outcome, option)
    assert not out.exists()
