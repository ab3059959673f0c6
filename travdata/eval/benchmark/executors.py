"""Where runs execute: inline (tests), a local process pool (default) or Ray; progress comes back on a queue.

Each executor takes (spec, run_dir) jobs and an `on_progress(run_id, completed, total)` callback and calls
`on_done(result)` as runs finish. A run that raises stops the benchmark after the other running jobs end;
finished runs keep their result files, so the next invocation resumes with the rest. Local pool workers die
with the benchmark process (`travdata.io.worker_pool.ParentBoundPool`), even when it is SIGKILLed; Ray's
workers are Ray's to clean up (a local instance started here is shut down when the runs end, and Ray's own
processes exit with the driver).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, wait
from typing import Any

from travdata.errors import ConfigError, TravdataError
from travdata.eval.benchmark.runs import run_job
from travdata.io.worker_pool import EXECUTORS, ParentBoundPool, check_executor, worker_queue

Job = tuple[dict[str, Any], str]
ProgressFn = Callable[[str, int, int], None]
DoneFn = Callable[[dict[str, Any]], None]


class _DirectQueue:
    """A queue stand-in for inline runs: forwards progress immediately."""

    def __init__(self, on_progress: ProgressFn) -> None:
        self.on_progress = on_progress

    def put(self, item: tuple[str, int, int]) -> None:
        self.on_progress(*item)


def execute(
    jobs: Sequence[Job],
    executor: str,
    workers: int,
    on_progress: ProgressFn,
    on_done: DoneFn,
    ray_address: str | None = None,
) -> None:
    """Run every job with `executor`; raise the first failure as a TravdataError after the pool drains.

    Refuses an unknown executor or `workers` < 1 (ConfigError) before running anything; callers with work of
    their own before this (the benchmark's stages 2-3) should call `check_executor` first, too.
    """
    check_executor(executor, workers)
    if not jobs:
        return
    if executor == "inline":
        q = _DirectQueue(on_progress)
        for spec, run_dir in jobs:
            on_done(run_job(spec, run_dir, q))
        return
    if executor == "process":
        _process_pool(jobs, workers, on_progress, on_done)
    else:
        _ray(jobs, workers, on_progress, on_done, ray_address)


def _run_in_pool(spec: dict[str, Any], run_dir: str) -> dict[str, Any]:
    """Pool worker entry point: `run_job` reporting progress on the pool's queue."""
    return run_job(spec, run_dir, worker_queue())


def _process_pool(jobs: Sequence[Job], workers: int, on_progress: ProgressFn, on_done: DoneFn) -> None:
    errors: list[str] = []
    with ParentBoundPool(workers) as pool:
        pending = {pool.submit(_run_in_pool, spec, run_dir): spec["run_id"] for spec, run_dir in jobs}
        while pending:
            done, _ = wait(list(pending), timeout=0.5, return_when=FIRST_COMPLETED)
            for item in pool.drain():
                on_progress(*item)
            for fut in done:
                run_id = pending.pop(fut)
                try:
                    on_done(fut.result())
                except Exception as exc:  # reported with the run id and raised below
                    errors.append(f"{run_id}: {type(exc).__name__}: {exc}")
        for item in pool.drain():
            on_progress(*item)
    if errors:
        raise TravdataError(
            f"{len(errors)} benchmark run(s) failed (finished runs are kept; rerun to resume): " + "; ".join(errors)
        )


def _ray(jobs: Sequence[Job], workers: int, on_progress: ProgressFn, on_done: DoneFn, ray_address: str | None) -> None:
    try:
        import ray
        from ray.util.queue import Queue
    except ImportError as exc:
        raise ConfigError("--executor ray needs Ray: pip install 'travdata[ray]'") from exc
    started = not ray.is_initialized()
    if started:
        if ray_address:
            ray.init(address=ray_address, log_to_driver=False)
        else:
            ray.init(num_cpus=max(1, workers), include_dashboard=False, log_to_driver=False)
    try:
        q = Queue()
        remote = ray.remote(num_cpus=1)(run_job)
        pending = {remote.remote(spec, run_dir, q): spec["run_id"] for spec, run_dir in jobs}
        errors: list[str] = []
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1, timeout=0.5)
            while not q.empty():
                on_progress(*q.get())
            for ref in done:
                run_id = pending.pop(ref)
                try:
                    on_done(ray.get(ref))
                except Exception as exc:  # Ray wraps worker errors; reported below
                    errors.append(f"{run_id}: {type(exc).__name__}: {exc}")
        if errors:
            raise TravdataError(
                f"{len(errors)} benchmark run(s) failed on Ray (finished runs are kept; rerun to resume): "
                + "; ".join(errors)
            )
    finally:
        if started:
            ray.shutdown()


__all__ = ["EXECUTORS", "check_executor", "execute"]
