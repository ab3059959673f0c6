"""How far a Stage-4 run is, as one event type from the run (a pool worker or Ray task) to the driver's bars.

A run counts progress units (runs.run_budget: environment steps, BC's gradient steps) with a `RunProgress`,
which sends a `ProgressEvent` on the executor's queue at most every REPORT_EVERY units; the driver
(runner.run_benchmark) sets the run's bar from each event it receives.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

REPORT_EVERY = 10
"""A run sends an event every this many units (and at its last one): on Ray each event is a queue-actor call."""


@dataclass(frozen=True)
class ProgressEvent:
    """Run `run_id` has done `completed` of its `total` progress units."""

    run_id: str
    completed: int
    total: int

    def __post_init__(self) -> None:
        if self.completed < 0 or self.total < 0:
            raise ValueError(f"progress of {self.run_id}: {self.completed}/{self.total} must not be negative")


class RunProgress:
    """Counts one run's progress units and sends them to `queue` (None: counts only) as ProgressEvents."""

    def __init__(self, run_id: str, total: int, queue: Any = None) -> None:
        self.run_id, self.total, self.queue, self.done = run_id, total, queue, 0

    def step(self, n: int = 1) -> None:
        """`n` more units done; sends an event at every REPORT_EVERY-th unit and once the total is reached."""
        self.done += n
        if self.done % REPORT_EVERY == 0 or self.done >= self.total:
            self.send(ProgressEvent(self.run_id, self.done, self.total))

    def finish(self) -> None:
        """The run has ended: report it complete."""
        self.send(ProgressEvent(self.run_id, self.total, self.total))

    def send(self, event: ProgressEvent) -> None:
        """Put `event` on the queue; travdata.io.worker_pool.run_jobs hands it to the driver's on_progress."""
        if self.queue is not None:
            self.queue.put(event)


__all__ = ["REPORT_EVERY", "ProgressEvent", "RunProgress"]
