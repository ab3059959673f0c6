"""Where runs execute: inline (tests), a local process pool (default) or Ray; progress comes back on a queue.

`execute` takes (RunSpec, run_dir) jobs and an `on_progress(ProgressEvent)` callback and calls
`on_done(result)` as runs finish, through `travdata.io.worker_pool.run_jobs` (the executor conversion uses too).
A run that raises stops the benchmark after the other running jobs end; finished runs keep their result files,
so the next invocation resumes with the rest. Local pool workers die with the benchmark process
(`travdata.io.worker_pool.ParentBoundPool`), even when it is SIGKILLed; Ray's workers are Ray's to clean up (a
local instance started here is shut down when the runs end, and Ray's own processes exit with the driver).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from travdata.errors import TravdataError
from travdata.eval.benchmark.progress import ProgressEvent
from travdata.eval.benchmark.run_spec import RunSpec
from travdata.eval.benchmark.runs import run_job
from travdata.io.worker_pool import EXECUTORS, check_executor, run_jobs

Job = tuple[RunSpec, str]
"""A run and the folder it writes."""
ProgressFn = Callable[[ProgressEvent], None]
DoneFn = Callable[[dict[str, Any]], None]


def execute(
    jobs: Sequence[Job],
    executor: str,
    workers: int,
    on_progress: ProgressFn,
    on_done: DoneFn,
    ray_address: str | None = None,
) -> None:
    """Run every job with `executor`; raise the failures as one TravdataError after the pool drains.

    Refuses an unknown executor or `workers` < 1 (ConfigError) before running anything; callers with work of
    their own before this (the benchmark's stages 2-3) should call `check_executor` first, too.
    """
    # Each queued item is one ProgressEvent (progress.RunProgress.send).
    failures = run_jobs(
        run_job, jobs, executor, workers, on_progress, lambda _index, result: on_done(result), ray_address
    )
    if failures:
        where = " on Ray" if executor == "ray" else ""
        raise TravdataError(
            f"{len(failures)} benchmark run(s) failed{where} (finished runs are kept; rerun to resume): "
            + "; ".join(f"{jobs[i][0].run_id}: {type(exc).__name__}: {exc}" for i, exc in failures.items())
        )


__all__ = ["EXECUTORS", "check_executor", "execute"]
