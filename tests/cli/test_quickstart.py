"""`travdata quickstart` records, converts and summarises one run, and follows the one overwrite rule."""

from __future__ import annotations

from pathlib import Path

import pytest
from bad_input_helpers import assert_one_line_error, run_cli, tree_state

from travdata.io.output_dir import is_dataset_dir


def test_quickstart_refuses_an_earlier_run_and_replaces_it_with_overwrite(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "qs"
    outcome = run_cli(["quickstart", "-o", str(out), "--seconds", "2"], capsys, monkeypatch)
    assert outcome.exit_code == 0, outcome.stderr
    assert is_dataset_dir(out / "dataset") and (out / "train_human.mcap").is_file() and (out / "scene.png").is_file()
    before = tree_state(out)
    refused = run_cli(["quickstart", "-o", str(out), "--seconds", "2"], capsys, monkeypatch)
    assert_one_line_error(refused, str(out / "train_human.mcap"), "already exists", "--overwrite")
    assert tree_state(out) == before
    again = run_cli(["quickstart", "-o", str(out), "--seconds", "1", "--overwrite"], capsys, monkeypatch)
    assert again.exit_code == 0, again.stderr
    log = str(out / "train_human.mcap")
    assert tree_state(out)[log] != before[log] and is_dataset_dir(out / "dataset")  # 1 s now, not 2
    assert not [p.name for p in out.iterdir() if ".partial" in p.name]
