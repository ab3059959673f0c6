"""Progress for logs: when the progress stream is not a terminal (nohup, a cluster job, CI), a line per 10 %.

It offers the part of rich.progress.Progress that travdata's long jobs call (add_task, advance, update,
tasks), so a run redirected to a file still says how far it is instead of staying silent until the end.
`phase` is the progress of a step that cannot count its work: a spinner with the elapsed time on a terminal,
a line when it starts and one when it ends otherwise. Commands draw both on stderr (cli/output.py).
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

from rich.console import Console


@dataclass
class LineTask:
    """One task's counters, as rich's Task exposes them (description, total, completed)."""

    description: str
    total: float | None
    completed: float = 0.0
    started: float = field(default_factory=time.monotonic)
    reported_decile: int = -1


class LineProgress:
    """A drop-in for rich.progress.Progress that prints plain lines at every tenth of each task."""

    def __init__(self, console: Console) -> None:
        self.console = console
        self.tasks: list[LineTask] = []

    def __enter__(self) -> LineProgress:
        return self

    def __exit__(self, *exc: Any) -> None:
        return None

    def add_task(self, description: str, total: float | None = None, completed: float = 0.0, **_: Any) -> int:
        """Register a task; returns its id (an index into `tasks`)."""
        self.tasks.append(LineTask(description.strip(), total, completed))
        self._report(len(self.tasks) - 1)
        return len(self.tasks) - 1

    def advance(self, task_id: int, advance: float = 1.0) -> None:
        """Add `advance` to the task's completed count."""
        self.tasks[task_id].completed += advance
        self._report(task_id)

    def update(self, task_id: int, completed: float | None = None, total: float | None = None, **_: Any) -> None:
        """Set the task's completed count and/or total."""
        task = self.tasks[task_id]
        if total is not None:
            task.total = total
        if completed is not None:
            task.completed = completed
        self._report(task_id)

    def _report(self, task_id: int) -> None:
        task = self.tasks[task_id]
        if not task.total:
            return
        decile = min(10, int(10 * task.completed / task.total))
        if decile <= task.reported_decile:
            return
        task.reported_decile = decile
        minutes = (time.monotonic() - task.started) / 60
        done = f"{task.completed:.0f}/{task.total:.0f}"
        line = f"{task.description}: {10 * decile}% ({done}, {minutes:.1f} min)"
        self.console.print(line, markup=False, emoji=False, highlight=False)  # descriptions hold users' names


def make_progress(console: Console, columns: tuple[Any, ...]) -> Any:
    """rich's live bars on a terminal, plain lines otherwise."""
    if console.is_terminal:
        from rich.progress import Progress  # lazy: only a terminal draws bars; kept off `travdata --help`

        return Progress(*columns, console=console)
    return LineProgress(console)


@contextmanager
def phase(console: Console, description: str) -> Iterator[None]:
    """Show `description` while the block runs: a spinner and elapsed time on a terminal, else start/end lines.

    For library calls that report no progress of their own; the description names the step and its size.
    """
    started = time.monotonic()
    if console.is_terminal:  # rich.progress lazy, as in make_progress
        from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

        columns = (SpinnerColumn(finished_text="done"), TextColumn("{task.description}", markup=False),
                   TimeElapsedColumn())
        with Progress(*columns, console=console) as bar:
            task = bar.add_task(description, total=None)
            yield
            bar.update(task, total=1, completed=1)
        return
    console.print(f"{description} ...", markup=False, emoji=False, highlight=False)
    yield
    seconds = time.monotonic() - started
    console.print(f"{description}: done ({seconds:.1f} s)", markup=False, emoji=False, highlight=False)


__all__ = ["LineProgress", "make_progress", "phase"]
