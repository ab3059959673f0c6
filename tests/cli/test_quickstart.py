"""`travdata quickstart` records, converts and summarises one run, and can be run again into the same folder."""

from __future__ import annotations

from pathlib import Path

import pytest
from bad_input_helpers import run_cli

from travdata.io.output_dir import is_dataset_dir


def test_quickstart_runs_twice_into_the_same_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "qs"
    for _ in range(2):  # the second run replaces the first run's log and dataset (--overwrite is its default)
        outcome = run_cli(["quickstart", "--out", str(out), "--seconds", "2"], capsys, monkeypatch)
        assert outcome.exit_code == 0, outcome.stderr
        assert is_dataset_dir(out / "dataset") and (out / "train_human.mcap").is_file()
    assert not [p.name for p in out.iterdir() if ".partial" in p.name]


def test_quickstart_without_overwrite_refuses_an_earlier_run(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                             monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "qs"
    assert run_cli(["quickstart", "--out", str(out), "--seconds", "2"], capsys, monkeypatch).exit_code == 0
    log = (out / "train_human.mcap").read_bytes()
    outcome = run_cli(["quickstart", "--out", str(out), "--seconds", "2", "--no-overwrite"], capsys, monkeypatch)
    assert outcome.exit_code == 2 and "already exists" in outcome.stderr
    assert (out / "train_human.mcap").read_bytes() == log
