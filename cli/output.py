"""How every command reports: its summary on stdout (text, or one JSON document with --json), progress on stderr.

The one rule, shared by every command that writes or summarises:
- `--out/-o` names what it writes; an existing output is refused unless `--overwrite` (travdata.io.output_dir's
  checks, before any work); `--json` replaces the text summary with one JSON document on stdout, and nothing
  else is printed on stdout then.
- Progress (bars, spinners, per-tenth lines when its stream is not a terminal) goes to stdout beside the text
  summary, and to stderr with `--json`, so stdout then holds the JSON alone (`progress_console`). Errors are
  always one line on stderr (cli/errors.py), with no progress line beside them unless --json is given.
- LeRobot's own tqdm bars are silenced while travdata draws its own (`quiet_lerobot`).

Kept light (no numpy, torch or LeRobot at import), since `travdata --help` imports it.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import asdict, is_dataclass
from pathlib import Path
from typing import Any

import typer
from rich.console import Console

JSON_HELP = "Print the summary as one JSON document on stdout instead of text (progress moves to stderr)."
OVERWRITE_HELP = "Replace the output(s) if they exist (never an input, and only an output of the same kind)."


def progress_console(as_json: bool) -> Console:
    """Where progress goes: stdout beside the text summary, or stderr when --json keeps stdout for the JSON.

    Plain text (no markup or emoji), so users' names are printed as they are.
    """
    return Console(stderr=as_json, markup=False, emoji=False, highlight=False)


def jsonable(value: Any) -> Any:
    """`value` as plain JSON types: paths as strings, numpy scalars and arrays as numbers and lists, dataclasses
    as dicts, and NaN or infinities as null (strict JSON has no NaN)."""
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, bool | int | str) or value is None:
        return value
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple | set | frozenset):
        return [jsonable(v) for v in value]
    if is_dataclass(value) and not isinstance(value, type):
        return jsonable(asdict(value))
    if hasattr(value, "tolist"):  # numpy scalar or array, without importing numpy here
        return jsonable(value.tolist())
    return str(value)


def print_json(document: Any) -> None:
    """Write `document` (made `jsonable`) to stdout as indented, key-sorted JSON."""
    typer.echo(json.dumps(jsonable(document), indent=2, sort_keys=True, allow_nan=False))


@contextmanager
def quiet_lerobot() -> Iterator[None]:
    """Silence the progress bars of LeRobot, datasets and huggingface_hub for the duration of a command.

    tqdm reads TQDM_DISABLE when it is first imported, so the variable is set before any of them loads (every
    command imports them lazily); datasets' and huggingface_hub's own switches are turned off and back on.
    """
    previous = os.environ.get("TQDM_DISABLE")
    os.environ["TQDM_DISABLE"] = "1"
    restore: list[Any] = []
    try:  # lazy, and after TQDM_DISABLE is set: tqdm reads it on its first import (datasets also costs ~2.5 s)
        import datasets

        if datasets.is_progress_bar_enabled():
            datasets.disable_progress_bars()
            restore.append(datasets.enable_progress_bars)
    except ImportError:  # comes with lerobot; without it there is nothing to silence
        pass
    try:  # lazy, as datasets above
        from huggingface_hub.utils import are_progress_bars_disabled, disable_progress_bars, enable_progress_bars

        if not are_progress_bars_disabled():
            disable_progress_bars()
            restore.append(enable_progress_bars)
    except ImportError:
        pass
    try:
        yield
    finally:
        for undo in restore:
            undo()
        if previous is None:
            os.environ.pop("TQDM_DISABLE", None)
        else:
            os.environ["TQDM_DISABLE"] = previous


__all__ = ["JSON_HELP", "OVERWRITE_HELP", "jsonable", "print_json", "progress_console", "quiet_lerobot"]
