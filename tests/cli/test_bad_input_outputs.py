"""Outputs that would destroy a user's files are refused with one line, exit 2, and nothing touched.

`convert logs --overwrite` used to delete the log folder when `--out` was that folder or one above it, and any
other folder that was not a dataset. Each case here snapshots the files before and after the real CLI run.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from bad_input_helpers import assert_one_line_error, run_cli, tree_state

from travdata.io.convert.sample_log import SampleLogSpec, write_sample_log
from travdata.io.output_dir import is_dataset_dir

SPEC = SampleLogSpec(duration_s=2.0)


@pytest.fixture
def log_dir(tmp_path: Path) -> Path:
    """tmp/robot/logs/ holding two short sample logs, converted as one split log or two logs."""
    folder = tmp_path / "robot" / "logs"
    folder.mkdir(parents=True)
    write_sample_log(folder / "a.mcap", "mcap", SPEC)
    write_sample_log(folder / "b.mcap", "mcap", SPEC)
    return folder


def _convert(logs: list[Path], out: Path, *extra: str) -> list[str]:
    return ["convert", "logs", *map(str, logs), "--out", str(out), *extra]


@pytest.mark.parametrize(
    ("where", "why"),
    [
        ("the log folder", "contains the input"),
        ("its parent", "contains the input"),
        ("its grandparent", "contains the input"),
    ],
)
def test_out_holding_the_logs_is_refused_with_overwrite(log_dir: Path, capsys: pytest.CaptureFixture[str],
                                                        monkeypatch: pytest.MonkeyPatch, where: str,
                                                        why: str) -> None:
    out = {"the log folder": log_dir, "its parent": log_dir.parent, "its grandparent": log_dir.parent.parent}[where]
    before = tree_state(out)
    outcome = run_cli(_convert([log_dir / "a.mcap", log_dir / "b.mcap"], out, "--overwrite"), capsys, monkeypatch)
    assert_one_line_error(outcome, str(out), why)
    assert tree_state(out) == before


def test_out_that_is_the_log_folder_given_as_one_log_is_refused(log_dir: Path, capsys: pytest.CaptureFixture[str],
                                                                monkeypatch: pytest.MonkeyPatch) -> None:
    before = tree_state(log_dir)
    outcome = run_cli(_convert([log_dir], log_dir, "--overwrite"), capsys, monkeypatch)
    assert_one_line_error(outcome, str(log_dir), "contains the input")
    assert tree_state(log_dir) == before


def test_out_through_a_symlink_to_the_log_folder_is_refused(log_dir: Path, tmp_path: Path,
                                                            capsys: pytest.CaptureFixture[str],
                                                            monkeypatch: pytest.MonkeyPatch) -> None:
    alias = tmp_path / "alias"
    alias.symlink_to(log_dir.parent, target_is_directory=True)
    before = tree_state(log_dir.parent)
    outcome = run_cli(_convert([log_dir / "a.mcap"], alias / "logs", "--overwrite"), capsys, monkeypatch)
    assert_one_line_error(outcome, str(alias / "logs"), f"which is {log_dir}", "contains the input")
    assert tree_state(log_dir.parent) == before


@pytest.mark.parametrize("content", ["files", "empty"])
def test_out_an_existing_folder_that_is_not_a_dataset_is_refused_with_overwrite(
        log_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch,
        content: str) -> None:
    photos = tmp_path / "photos"
    photos.mkdir()
    if content == "files":
        (photos / "holiday.jpg").write_bytes(b"\xff\xd8 a photo")
        (photos / "2024").mkdir()
        (photos / "2024" / "beach.jpg").write_bytes(b"\xff\xd8 another")
    before = tree_state(photos, log_dir)
    outcome = run_cli(_convert([log_dir / "a.mcap"], photos, "--overwrite"), capsys, monkeypatch)
    assert_one_line_error(outcome, str(photos), "not a dataset")
    assert tree_state(photos, log_dir) == before


def test_out_an_existing_file_is_refused_with_overwrite(log_dir: Path, tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str],
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    notes = tmp_path / "notes.txt"
    notes.write_text("keep me")
    before = tree_state(notes, log_dir)
    outcome = run_cli(_convert([log_dir / "a.mcap"], notes, "--overwrite"), capsys, monkeypatch)
    assert_one_line_error(outcome, str(notes), "is a file")
    assert tree_state(notes, log_dir) == before


def test_existing_dataset_without_overwrite_is_refused(log_dir: Path, tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str],
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "dataset"
    assert run_cli(_convert([log_dir / "a.mcap"], out), capsys, monkeypatch).exit_code == 0
    before = tree_state(out)
    outcome = run_cli(_convert([log_dir / "b.mcap"], out), capsys, monkeypatch)
    assert_one_line_error(outcome, str(out), "already exists", "--overwrite")
    assert tree_state(out) == before


def test_existing_dataset_is_replaced_with_overwrite(log_dir: Path, tmp_path: Path,
                                                     capsys: pytest.CaptureFixture[str],
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    out = tmp_path / "dataset"
    assert run_cli(_convert([log_dir / "a.mcap"], out), capsys, monkeypatch).exit_code == 0
    one_log = LeRobotDataset("local/dataset", root=out).meta.total_episodes
    logs_before = tree_state(log_dir)
    outcome = run_cli(_convert([log_dir / "a.mcap", log_dir / "b.mcap"], out, "--overwrite"), capsys, monkeypatch)
    assert outcome.exit_code == 0, outcome.stderr
    assert is_dataset_dir(out)
    assert LeRobotDataset("local/dataset", root=out).meta.total_episodes == 2 * one_log
    assert tree_state(log_dir) == logs_before
    assert [p.name for p in tmp_path.iterdir() if ".partial" in p.name] == []


def test_sim_record_refuses_an_existing_log(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    log = tmp_path / "run.mcap"
    write_sample_log(log, "mcap", SPEC)
    before = tree_state(tmp_path)
    outcome = run_cli(["sim", "record", "--seconds", "0.2", "-o", str(log)], capsys, monkeypatch)
    assert_one_line_error(outcome, str(log), "already exists")
    assert tree_state(tmp_path) == before
