"""The convert commands through Typer's runner, and once as a real subprocess."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from helpers.mcap_copy import ExtraChannel, copy_mcap
from travdata.cli import convert as cli_convert
from travdata.cli.app import app
from typer.testing import CliRunner

from travdata.io.convert import convert_many, dataset_features, mapping
from travdata.io.convert.sample_log import SampleLogSpec, write_sample_log
from travdata.io.logs import log_writer

runner = CliRunner()


def test_version() -> None:
    from travdata import __version__

    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0 and __version__ in result.output


def test_help_teaches_the_flow() -> None:
    result = runner.invoke(app, ["convert", "logs", "--help"])
    assert result.exit_code == 0
    for option in ("--out", "--mapping", "--fps", "--workers", "--executor", "--skip-bad"):
        assert option in result.output


def test_inspect_lists_topics_with_rates(tmp_path: Path) -> None:
    log = write_sample_log(tmp_path / "s[bold].bag", "ros1", SampleLogSpec(duration_s=2.0))
    result = runner.invoke(app, ["convert", "inspect", str(log)])
    assert result.exit_code == 0, result.output
    assert "/odom" in result.output and "nav_msgs/msg/Odometry" in result.output and "50.0" in result.output
    assert "s[bold].bag" in result.output  # the log's name as given, not read as markup


@pytest.mark.parametrize(("compressed", "rgb", "depth"), [(False, "rgb8", "16UC1"),
                                                            (True, "jpeg", "16UC1; compressedDepth png")])
def test_inspect_json_gives_sizes_serialisation_and_image_encodings(tmp_path: Path, compressed: bool, rgb: str,
                                                                   depth: str) -> None:
    spec = SampleLogSpec(duration_s=2.0, compressed_images=compressed)
    log = write_sample_log(tmp_path / "s.mcap", "mcap", spec)
    result = runner.invoke(app, ["convert", "inspect", "--json", str(log)])
    assert result.exit_code == 0, result.output
    (inv,) = json.loads(result.output)
    topics = {t["topic"]: t for t in inv["topics"]}
    suffix = ("/compressed", "/compressedDepth") if compressed else ("", "")
    assert topics["/camera/color/image_raw" + suffix[0]]["image_encoding"] == rgb
    assert topics["/camera/depth/image_rect_raw" + suffix[1]]["image_encoding"] == depth
    odom = topics["/odom"]
    assert odom["image_encoding"] is None and odom["serialization"] == "cdr" and odom["unreadable"] is None
    assert odom["count"] == 100 and odom["last_ns"] > odom["first_ns"]
    # Each topic's bytes are the sum of its serialised messages: a raw image carries at least its pixels.
    assert all(t["total_bytes"] > 0 for t in inv["topics"])
    colour = topics["/camera/color/image_raw" + suffix[0]]
    if not compressed:
        assert colour["total_bytes"] >= colour["count"] * spec.width * spec.height * 3


def test_sample_log_then_convert_prints_a_summary_with_names_as_given(tmp_path: Path) -> None:
    log = tmp_path / "s[red]:smile:.mcap"  # rich markup and emoji codes in a name are printed as they are
    assert runner.invoke(app, ["convert", "sample-log", str(log), "--seconds", "3"]).exit_code == 0
    result = runner.invoke(app, ["convert", "logs", str(log), "--out", str(tmp_path / "ds")])
    assert result.exit_code == 0, result.output
    assert "frames" in result.output and "Worst staleness" in result.output
    assert "s[red]:smile:.mcap" in result.output
    assert (tmp_path / "ds" / "meta" / "info.json").exists()


@pytest.mark.parametrize(
    ("choices", "library"),
    [
        (cli_convert.Preset, tuple(mapping.PRESETS)),
        (cli_convert.TimeSource, mapping.TIME_SOURCES),
        (cli_convert.Executor, convert_many.EXECUTORS),
        (cli_convert.DepthFormat, dataset_features.DEPTH_FORMATS),
        (cli_convert.LogFormat, log_writer.LOG_FORMATS),
    ],
)
def test_option_choices_are_the_library_values(choices, library: tuple[str, ...]) -> None:
    assert [c.value for c in choices] == list(library)


def test_help_lists_the_choices() -> None:
    result = runner.invoke(app, ["convert", "logs", "--help"], env={"COLUMNS": "200"})
    assert result.exit_code == 0
    for value in ("process", "ray", "inline", "video", "float32", "header", "log"):
        assert value in result.output, value


def test_bad_log_gives_one_line_error_and_exit_2(tmp_path: Path) -> None:
    bad = tmp_path / "broken.mcap"
    bad.write_bytes(b"\x89MCAP0\r\n" + bytes(100))
    result = subprocess.run(
        [sys.executable, "-m", "travdata.cli.app", "convert", "logs", str(bad), "--out", str(tmp_path / "ds")],
        capture_output=True, text=True, timeout=300,
    )
    assert result.returncode == 2
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and "broken.mcap" in lines[0], result.stderr
    assert not (tmp_path / "ds").exists()


def test_debug_shows_the_traceback(tmp_path: Path) -> None:
    result = subprocess.run(
        [sys.executable, "-m", "travdata.cli.app", "--debug", "convert", "logs", str(tmp_path / "missing.bag"),
         "--out", str(tmp_path / "ds")],
        capture_output=True, text=True, timeout=300,
    )
    assert result.returncode != 0
    assert "Traceback" in result.stderr and "missing.bag" in result.stderr


def test_sample_log_into_a_new_folder(tmp_path: Path) -> None:
    out = tmp_path / "new" / "folder" / "s.mcap"
    result = runner.invoke(app, ["convert", "sample-log", str(out), "--seconds", "1"])
    assert result.exit_code == 0, result.output
    assert out.exists()


def test_skip_bad_lists_every_failed_log_by_its_path(tmp_path: Path) -> None:
    good = write_sample_log(tmp_path / "good.mcap", "mcap", SampleLogSpec(duration_s=2.0))
    bad = [tmp_path / day / "run[1].mcap" for day in ("mon", "tue")]  # same name, different folders
    for path in bad:
        path.parent.mkdir()
        path.write_bytes(b"\x89MCAP0\r\n" + bytes(64))
    result = runner.invoke(app, ["convert", "logs", str(good), *map(str, bad), "--out", str(tmp_path / "ds"),
                                 "--skip-bad", "--executor", "inline"])
    assert result.exit_code == 0, result.output
    failed = [line for line in result.output.splitlines() if line.startswith("failed: ")]
    assert [line.split(": ")[1] for line in failed] == [str(p) for p in bad]


def _summary_of(out: Path) -> dict:
    """The log's summary as recorded in the dataset's meta/travdata.json."""
    from travdata.io.convert.convert_many import read_provenance

    (summary,) = read_provenance(out)["logs"]
    return summary


def _note_lines(output: str, kind: str) -> list[str]:
    return [line for line in output.splitlines() if line.startswith(f"{kind}: ")]


def test_summary_reports_clipped_depth_and_the_range_that_fits(tmp_path: Path) -> None:
    log = write_sample_log(tmp_path / "s.mcap", "mcap", SampleLogSpec(duration_s=2.0))  # depth 1.0 m to ~1.8 m
    out = tmp_path / "ds"
    result = runner.invoke(app, ["convert", "logs", str(log), "--out", str(out), "--depth-max-m", "1.2"])
    assert result.exit_code == 0, result.output
    recorded = _summary_of(out)
    assert recorded["depth_out_of_range_pixels"] > 0 and recorded["suggested_depth_max_m"] >= 1.2
    (line,) = _note_lines(result.output, "depth")
    assert line.startswith("depth: s.mcap: ")
    assert f"{recorded['depth_out_of_range_pixels']} depth pixels in {recorded['depth_out_of_range_frames']} " in line
    assert f"--depth-max-m {recorded['suggested_depth_max_m']:g}" in line


def test_summary_is_silent_about_depth_that_fits(tmp_path: Path) -> None:
    log = write_sample_log(tmp_path / "s.mcap", "mcap", SampleLogSpec(duration_s=2.0))
    result = runner.invoke(app, ["convert", "logs", str(log), "--out", str(tmp_path / "ds")])
    assert result.exit_code == 0, result.output
    assert _summary_of(tmp_path / "ds")["depth_out_of_range_pixels"] == 0
    assert not _note_lines(result.output, "depth")


def test_summary_says_which_clock_each_role_used(tmp_path: Path) -> None:
    log = write_sample_log(tmp_path / "s.mcap", "mcap", SampleLogSpec(duration_s=2.0))
    result = runner.invoke(app, ["convert", "logs", str(log), "--out", str(tmp_path / "ds")])
    assert result.exit_code == 0, result.output
    clock_by_role = _summary_of(tmp_path / "ds")["clock_by_role"]
    (line,) = _note_lines(result.output, "clock")
    assert clock_by_role["odometry"] == "header" and clock_by_role["command"] != "header"  # /cmd_vel has no header
    for clock in set(clock_by_role.values()):
        roles = ", ".join(r for r, c in clock_by_role.items() if c == clock)
        assert f"{clock} for {roles}" in line


def _with_protobuf_channel(src: Path, dst: Path, topic: str) -> Path:
    """`src` copied with mcap's Writer plus one protobuf channel (a message after each /odom), which travdata
    cannot decode."""
    schema = ("robot.Battery", "protobuf", b"\n\x0dbattery.proto")
    return copy_mcap(src, dst, extra=ExtraChannel(topic, "protobuf", b"\x08\x01", schema, after_topic="/odom"))


def test_summary_lists_unmapped_topics_it_could_not_decode(tmp_path: Path) -> None:
    plain = write_sample_log(tmp_path / "plain.mcap", "mcap", SampleLogSpec(duration_s=2.0))
    log = _with_protobuf_channel(plain, tmp_path / "robot.mcap", "/battery[state]")
    result = runner.invoke(app, ["convert", "logs", str(log), "--out", str(tmp_path / "ds")])
    assert result.exit_code == 0, result.output
    skipped = _summary_of(tmp_path / "ds")["skipped_topics"]
    assert list(skipped) == ["/battery[state]"]
    (line,) = _note_lines(result.output, "skipped topic")
    assert line.startswith("skipped topic: robot.mcap: /battery[state] ") and skipped["/battery[state]"] in line


def test_summary_says_when_a_float32_run_was_split_into_parts(tmp_path: Path, monkeypatch) -> None:
    from travdata.io.convert import convert_log

    log = write_sample_log(tmp_path / "s.mcap", "mcap", SampleLogSpec(duration_s=3.0))
    monkeypatch.setattr(convert_log, "EPISODE_BUFFER_BYTES", 4 * 64 * 48 * 4)  # about four depth frames a part
    result = runner.invoke(app, ["convert", "logs", str(log), "--out", str(tmp_path / "ds"), "--depth-format",
                                 "float32"])
    assert result.exit_code == 0, result.output
    continued = json.loads((tmp_path / "ds" / "meta" / "travdata.json").read_text())["logs"][0]["episode_continues"]
    assert sum(continued) >= 2
    assert f"{sum(continued)} episode(s) continue the one before" in result.output
