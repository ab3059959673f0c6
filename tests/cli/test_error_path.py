"""The CLI's one error path: plain one-line errors (exit 2), bugs named with the --debug re-run (exit 1)."""

from __future__ import annotations

from pathlib import Path

import pytest
from bad_input_helpers import assert_one_line_error, run_cli
from travdata.cli.errors import debug_command, error_message

import travdata.io.logs.open_log as open_log
from travdata.errors import ConfigError, CorruptLogError


def _garbage_log(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(b"\x89MCAP0\r\n" + bytes(64))
    return path


@pytest.mark.parametrize("name", ["run[red].mcap", "run[bold]x[/bold].mcap", ":smile:[link=x].mcap"])
def test_file_names_with_markup_are_printed_as_named(tmp_path: Path, capsys, monkeypatch, name: str) -> None:
    log = _garbage_log(tmp_path / name)
    outcome = run_cli(["convert", "inspect", log], capsys, monkeypatch)
    assert_one_line_error(outcome, name)


def test_a_message_with_a_closing_tag_does_not_break_the_printer(tmp_path: Path, capsys, monkeypatch) -> None:
    log = _garbage_log(tmp_path / "d[" / "bad].mcap")  # the path holds "[/bad]", a rich closing tag
    assert "[/bad]" in str(log)
    outcome = run_cli(["convert", "inspect", log], capsys, monkeypatch)
    assert_one_line_error(outcome, str(log))


def _raise_from_group_logs(monkeypatch: pytest.MonkeyPatch, exc: BaseException) -> None:
    def boom(paths):
        raise exc

    monkeypatch.setattr(open_log, "group_logs", boom)


def test_a_bug_is_one_line_naming_it_and_the_debug_rerun(tmp_path: Path, capsys, monkeypatch) -> None:
    _raise_from_group_logs(monkeypatch, ZeroDivisionError("boom [/x] here"))
    outcome = run_cli(["convert", "inspect", tmp_path / "a b.mcap"], capsys, monkeypatch)
    assert outcome.exit_code == 1, outcome
    (line,) = outcome.stderr_lines
    assert line.startswith("error: ") and "ZeroDivisionError" in line and "boom [/x] here" in line
    assert f"`travdata --debug convert inspect '{tmp_path / 'a b.mcap'}'`" in line
    assert "before the subcommand" in line
    assert "Traceback" not in outcome.stderr


def test_debug_lets_the_traceback_through(tmp_path: Path, capsys, monkeypatch) -> None:
    _raise_from_group_logs(monkeypatch, ZeroDivisionError("boom"))
    with pytest.raises(ZeroDivisionError):
        run_cli(["--debug", "convert", "inspect", tmp_path / "x.mcap"], capsys, monkeypatch)


def test_debug_lets_a_travdata_error_through(tmp_path: Path, capsys, monkeypatch) -> None:
    with pytest.raises(CorruptLogError):
        run_cli(["--debug", "convert", "inspect", _garbage_log(tmp_path / "x.mcap")], capsys, monkeypatch)


def test_debug_does_not_stick_to_the_next_run(tmp_path: Path, capsys, monkeypatch) -> None:
    log = _garbage_log(tmp_path / "x.mcap")
    with pytest.raises(CorruptLogError):
        run_cli(["--debug", "convert", "inspect", log], capsys, monkeypatch)
    assert_one_line_error(run_cli(["convert", "inspect", log], capsys, monkeypatch), "x.mcap")


def test_an_os_error_is_one_line_and_exit_2(tmp_path: Path, capsys, monkeypatch) -> None:
    _raise_from_group_logs(monkeypatch, PermissionError(13, "Permission denied", str(tmp_path / "locked.bag")))
    outcome = run_cli(["convert", "inspect", tmp_path / "locked.bag"], capsys, monkeypatch)
    assert_one_line_error(outcome, "Permission denied", "locked.bag")


def test_a_multi_line_message_is_folded_onto_one_line(tmp_path: Path, capsys, monkeypatch) -> None:
    _raise_from_group_logs(monkeypatch, ConfigError("first problem:\n  - second\n  - third"))
    outcome = run_cli(["convert", "inspect", tmp_path / "x.mcap"], capsys, monkeypatch)
    assert_one_line_error(outcome, "first problem: - second - third")


def _chained(message: str, cause: Exception) -> ConfigError:
    try:
        raise ConfigError(message) from cause
    except ConfigError as exc:
        return exc


def test_the_cause_is_said_once() -> None:
    cause = ValueError("could not parse 'x'")
    assert error_message(_chained("bad.yaml: could not parse 'x'", cause)) == "bad.yaml: could not parse 'x'"
    assert error_message(_chained("bad.yaml: broken", cause)) == (
        "bad.yaml: broken (caused by ValueError: could not parse 'x')"
    )


def test_the_debug_rerun_quotes_arguments_and_puts_debug_first() -> None:
    assert debug_command(["convert", "logs", "my log.mcap", "--debug"]) == "travdata --debug convert logs 'my log.mcap'"
