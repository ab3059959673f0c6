"""`convert logs` options (and images) that no dataset can hold: one line naming the option, exit 2, nothing written
or touched.

The frame rate must be a whole number (LeRobot stores fps as an integer, so 2.5 would be sampled every 0.4 s
but written as 2 fps) and at most what the colour video codec accepts; the depth range must be a positive
finite number of metres (0 or NaN wrote all-zero depth).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from bad_input_helpers import assert_one_line_error, run_cli, tree_state

from travdata.io.convert.sample_log import SampleLogSpec, write_sample_log

SPEC = SampleLogSpec(duration_s=1.0)


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_sample_log(tmp_path_factory.mktemp("logs") / "run.mcap", "mcap", SPEC)


def _refused(log: Path, tmp_path: Path, capsys, monkeypatch, option: str, value: str, *fragments: str) -> None:
    out = tmp_path / "out"
    before = tree_state(log.parent, tmp_path)
    outcome = run_cli(["convert", "logs", str(log), "--out", str(out), option, value], capsys, monkeypatch)
    assert_one_line_error(outcome, option, *fragments)
    assert not out.exists()
    assert tree_state(log.parent, tmp_path) == before


@pytest.mark.parametrize(("value", "fragment"), [
    ("0", "above 0"),
    ("-5", "above 0"),
    ("nan", "finite"),
    ("inf", "finite"),
    ("2.5", "whole number"),
    ("1000", "240"),
])
def test_unusable_fps_is_refused(log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                 monkeypatch: pytest.MonkeyPatch, value: str, fragment: str) -> None:
    _refused(log, tmp_path, capsys, monkeypatch, "--fps", value, fragment)


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf"])
def test_unusable_depth_range_is_refused(log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                         monkeypatch: pytest.MonkeyPatch, value: str) -> None:
    _refused(log, tmp_path, capsys, monkeypatch, "--depth-max-m", value, "above 0")


def test_a_whole_fps_written_as_a_float_converts_at_that_rate(log: Path, tmp_path: Path,
                                                              capsys: pytest.CaptureFixture[str],
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    import json

    out = tmp_path / "out"
    outcome = run_cli(["convert", "logs", str(log), "--out", str(out), "--fps", "10.0"], capsys, monkeypatch)
    assert outcome.exit_code == 0, outcome.stderr
    info = json.loads((out / "meta" / "info.json").read_text())
    assert info["fps"] == 10


def test_images_too_small_for_the_video_codecs_are_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                           monkeypatch: pytest.MonkeyPatch) -> None:
    # SVT-AV1 dies of SIGFPE on frames under 32 px wide, which took the whole conversion down without a word.
    log = write_sample_log(tmp_path / "tiny.mcap", "mcap", SampleLogSpec(duration_s=1.0, width=16, height=12))
    out = tmp_path / "out"
    before = tree_state(tmp_path)
    outcome = run_cli(["convert", "logs", str(log), "--out", str(out)], capsys, monkeypatch)
    assert_one_line_error(outcome, str(log), "/camera/color/image_raw", "16x12", "32x16")
    assert tree_state(tmp_path) == before
