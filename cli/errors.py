"""The CLI's one error path: a user's error is one plain line and exit 2; a bug is one line and a --debug hint.

Every command runs inside `run_guarded`, so no command prints its own errors. Typer's own usage errors (an
option value that is not one of its choices, a missing argument) are Typer's to show, with exit status 2. The line is written to stderr as
plain text (never rich markup: a file called `run[red].mcap` is printed as it is named), on one line (newlines
in a message are folded), and the cause is appended only when the message does not already hold it.
"""

from __future__ import annotations

import re
import shlex
import sys
from collections.abc import Callable, Sequence
from typing import NoReturn

from travdata.errors import TravdataError

EXIT_USER_ERROR = 2
"""Exit status for bad input, config or artifacts (a TravdataError) and for OS errors (missing file, full disk)."""
EXIT_BUG = 1
"""Exit status for anything else: an exception travdata did not raise on purpose."""

_state = {"debug": False}


def set_debug(enabled: bool) -> None:
    """Remember whether the user asked for full tracebacks."""
    _state["debug"] = enabled


def one_line(text: str) -> str:
    """`text` with every line break (and the indentation around it) folded into one space."""
    return re.sub(r"[ \t]*[\r\n]+[ \t]*", " ", text).strip()


def error_message(exc: BaseException) -> str:
    """What the user sees after `error: `: the message, then its cause unless the message already says it."""
    message = str(exc) or type(exc).__name__
    cause = exc.__cause__
    if cause is not None:
        cause_text = str(cause)
        if not cause_text or cause_text not in message:
            message += f" (caused by {type(cause).__name__}{': ' + cause_text if cause_text else ''})"
    return one_line(message)


def print_error(message: str) -> None:
    """Write `error: MESSAGE` as one plain-text line on stderr."""
    sys.stderr.write(f"error: {one_line(message)}\n")
    sys.stderr.flush()


def fail(message: str) -> NoReturn:
    """Print one error line and exit with EXIT_USER_ERROR (for a command that finds a problem itself)."""
    print_error(message)
    raise SystemExit(EXIT_USER_ERROR)


def debug_command(argv: Sequence[str]) -> str:
    """The command line that re-runs `argv` (arguments after the program name) with --debug, shell-quoted."""
    args = [a for a in argv if a != "--debug"]
    return shlex.join(["travdata", "--debug", *args])


def run_guarded(func: Callable[[], object], argv: Sequence[str] | None = None) -> None:
    """Run the Typer app (`func`); Typer handles its usage errors, help and exit codes itself.

    A TravdataError or OSError -> one line and exit 2; any other exception -> one line naming it
    and how to get the traceback, exit 1. With --debug, TravdataError, OSError and bugs propagate (traceback).
    `argv` (default sys.argv[1:]) is what the --debug hint repeats.
    """
    _state["debug"] = False  # set by the root callback; reset so an earlier in-process run does not leak
    try:
        func()
    except (TravdataError, OSError) as exc:
        # OSError: a path that does not exist, a full disk, no permission; as much the user's to fix.
        if _state["debug"]:
            raise
        print_error(error_message(exc))
        sys.exit(EXIT_USER_ERROR)
    except Exception as exc:
        if _state["debug"]:
            raise
        rerun = debug_command(sys.argv[1:] if argv is None else argv)
        print_error(
            f"internal error {type(exc).__name__}: {error_message(exc)}; this is a bug in travdata. "
            f"Re-run as `{rerun}` (--debug goes before the subcommand) for the traceback"
        )
        sys.exit(EXIT_BUG)


__all__ = [
    "EXIT_BUG",
    "EXIT_USER_ERROR",
    "debug_command",
    "error_message",
    "fail",
    "one_line",
    "print_error",
    "run_guarded",
    "set_debug",
]
