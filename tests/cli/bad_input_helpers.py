"""Shared checks for the bad-input tests: run the real CLI entry point, and prove nothing was written or touched.

`run_cli` calls `travdata.cli.app.main` in-process (the same path as the console script, including its error
handler), so an uncaught exception or a second error line shows up exactly as a user would see it.
"""

from __future__ import annotations

import hashlib
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
from travdata.cli.app import main


@dataclass(frozen=True)
class CliOutcome:
    """What one CLI invocation printed and how it exited."""

    exit_code: int
    stdout: str
    stderr: str

    @property
    def stderr_lines(self) -> list[str]:
        """Non-empty lines written to stderr."""
        return [line for line in self.stderr.splitlines() if line.strip()]


def run_cli(args: list[str], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> CliOutcome:
    """Run `travdata ARGS` through the console-script entry point and capture its output and exit status."""
    monkeypatch.setattr(sys, "argv", ["travdata", *map(str, args)])
    capsys.readouterr()
    code: int | str | None = 0
    try:
        main()
    except SystemExit as exc:
        code = exc.code
    out = capsys.readouterr()
    exit_code = code if isinstance(code, int) else (0 if code is None else 1)
    return CliOutcome(exit_code, out.out, out.err)


def assert_one_line_error(outcome: CliOutcome, *fragments: str) -> None:
    """Exit status 2, exactly one plain `error: ...` line on stderr, holding every fragment, and no traceback."""
    assert outcome.exit_code == 2, (outcome.exit_code, outcome.stdout, outcome.stderr)
    lines = outcome.stderr_lines
    assert len(lines) == 1, lines
    assert lines[0].startswith("error: "), lines
    assert "Traceback" not in outcome.stderr and "Traceback" not in outcome.stdout
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])


def assert_usage_error(outcome: CliOutcome, *fragments: str) -> None:
    """Exit status 2 from Typer's own check of an option value (a choice, a minimum), naming every fragment.

    Typer draws these itself (a usage line and a boxed message, not travdata's one line); what matters is that
    the value is refused before any work, with no traceback and nothing on stdout.
    """
    assert outcome.exit_code == 2, (outcome.exit_code, outcome.stdout, outcome.stderr)
    assert "Traceback" not in outcome.stderr and not outcome.stdout.strip(), (outcome.stdout, outcome.stderr)
    for fragment in fragments:
        assert fragment in outcome.stderr, (fragment, outcome.stderr)


def tree_state(*roots: Path) -> dict[str, tuple[int, str] | None]:
    """Path -> (size, sha256) for every file and None for every folder under `roots` (roots included).

    Compare the state before and after a command to prove it changed nothing there.
    """
    state: dict[str, tuple[int, str] | None] = {}
    for root in roots:
        root = Path(root)
        if not root.exists():
            continue
        items = [root, *sorted(root.rglob("*"))] if root.is_dir() else [root]
        for path in items:
            if path.is_dir():
                state[str(path)] = None
            else:
                data = path.read_bytes()
                state[str(path)] = (len(data), hashlib.sha256(data).hexdigest())
    return state
