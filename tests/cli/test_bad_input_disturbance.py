"""`travdata sim disturbance`: outputs it must not write are refused with one line, exit 2, nothing touched."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from bad_input_helpers import assert_one_line_error, run_cli, tree_state

SHORT = ["--seconds", "3", "--at", "2", "--window", "1", "--rate-hz", "5"]


def test_writes_png_and_json(tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch) -> None:
    out = tmp_path / "sigma.png"
    outcome = run_cli(["sim", "disturbance", "--out", out, "--json", *SHORT], capsys, monkeypatch)
    assert outcome.exit_code == 0, outcome.stderr
    summary = json.loads(outcome.stdout)
    assert summary["rise_ratio"] == pytest.approx(json.loads((tmp_path / "sigma.json").read_text())["rise_ratio"])
    assert out.read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize(
    ("args", "fragments"),
    [
        (["--out", "{tmp}/old.png"], ("already exists", "--overwrite")),
        (["--out", "{tmp}/taken.png"], ("JSON file", "taken.json", "already exists")),
        (["--out", "{tmp}/sigma.json"], ("must name a .png",)),
        (["--out", "{tmp}/new.png", "--push-speed", "0"], ("nothing disturbs",)),
        (["--out", "{tmp}/new.png", "--estimator", "builtin:tracking"], ("has no sigma",)),
        (["--out", "{tmp}/new.png", "--estimator", "{tmp}/missing.safetensors"], ("does not exist",)),
    ],
)
def test_bad_input_is_one_line(tmp_path: Path, capsys, monkeypatch, args: list[str], fragments: tuple) -> None:
    (tmp_path / "old.png").write_bytes(b"mine")
    (tmp_path / "taken.json").write_text("{}")
    before = tree_state(tmp_path)
    argv = ["sim", "disturbance", *(a.replace("{tmp}", str(tmp_path)) for a in args), *SHORT]
    assert_one_line_error(run_cli(argv, capsys, monkeypatch), *fragments)
    assert tree_state(tmp_path) == before
