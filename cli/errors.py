"""Turns travdata errors into one-line messages and a non-zero exit, unless --debug asks for a traceback."""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import NoReturn

from rich.console import Console

from travdata.errors import TravdataError

EXIT_USER_ERROR = 2
"""Exit status for bad input, config or artifacts (a TravdataError)."""

_state = {"debug": False}
err_console = Console(stderr=True)


def set_debug(enabled: bool) -> None:
    """Remember whether the user asked for full tracebacks."""
    _state["debug"] = enabled


def fail(message: str) -> NoReturn:
    """Print one error line and exit with EXIT_USER_ERROR."""
    err_console.print(f"[bold red]error:[/] {message}", highlight=False, soft_wrap=True)
    raise SystemExit(EXIT_USER_ERROR)


def run_guarded(func: Callable[[], object]) -> None:
    """Run the Typer app, converting a TravdataError or OSError into one line and exit status 2."""
    try:
        func()
    except (TravdataError, OSError) as exc:
        # OSError: a path that does not exist, a full disk, no permission; as much the user's to fix.
        if _state["debug"]:
            raise
        cause = f" (caused by {type(exc.__cause__).__name__}: {exc.__cause__})" if exc.__cause__ else ""
        err_console.print(f"[bold red]error:[/] {exc}{cause}", highlight=False, soft_wrap=True)
        err_console.print("[dim]run with --debug for the traceback[/]")
        sys.exit(EXIT_USER_ERROR)
