"""The one executor of travdata's parallel commands: inline, a pool of workers that die with their parent, or Ray.

`convert logs` and `benchmark` hand `run_jobs` a top-level function and its jobs; each job runs as
`fn(*job, queue)`, reports progress with `queue.put(item)` (the parent calls `on_progress(item)`) and its result
goes to `on_done(index, result)` as it finishes. By default the jobs run in a process pool. If the parent is killed
(SIGKILL, the kernel's OOM killer) it cannot shut the pool down, and an idle worker waits forever on a queue
whose other end it holds itself. So every worker of a `ParentBoundPool`, right after it starts, asks the
kernel to SIGKILL it when its parent dies (Linux `prctl(PR_SET_PDEATHSIG)`), and also runs a watchdog thread
that exits the process once `os.getppid()` changes (other systems, or a kernel that refuses the prctl).
Progress goes back on a plain `SimpleQueue` handed to each worker when it starts, not through a
`multiprocessing.Manager`, so no manager process is left behind either; the resource tracker exits by itself
once the parent and every worker have gone (it lives until the last of them closes its pipe).

Caveat of PR_SET_PDEATHSIG: the kernel sends the signal when the *thread* that started the worker ends. The
pool starts its workers from the thread that calls `submit`, so create, use and shut a pool in one thread that
outlives it (the `with` block below does exactly that).
"""

from __future__ import annotations

import ctypes
import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from typing import Any

from travdata.errors import ConfigError

EXECUTORS = ("process", "ray", "inline")
"""process: a local pool of spawned processes; ray: Ray tasks (a local instance or --ray-address); inline: this
process, one job after another (tests, debugging)."""

PR_SET_PDEATHSIG = 1
"""prctl option (linux/prctl.h): the signal this process gets when its parent dies."""
WATCHDOG_PERIOD_S = 0.5
"""How often a worker's watchdog thread checks that its parent is still alive."""
POLL_S = 0.1
"""How often `run_jobs` forwards the progress that pool or Ray workers sent while no job finished."""

_queue: Any = None
"""In a pool worker: the queue to the parent (set by the pool's initializer)."""


def check_executor(executor: str, workers: int) -> None:
    """Refuse an unknown executor or a worker count below 1 (ConfigError); call it before any work starts."""
    if executor not in EXECUTORS:
        raise ConfigError(f"unknown executor {executor!r}; choose one of {', '.join(EXECUTORS)}")
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError(f"--workers must be a whole number of at least 1, got {workers!r}")


def _watch_parent(parent_pid: int) -> None:
    while True:
        if os.getppid() != parent_pid:
            os._exit(1)  # the parent is gone: nobody will read our results, and no cleanup is owed to anyone
        time.sleep(WATCHDOG_PERIOD_S)


def die_with_parent(parent_pid: int) -> None:
    """Make this (child) process end when `parent_pid`, its parent, ends; call it first thing in the child.

    Linux: the kernel SIGKILLs this process when the parent's starting thread ends. Everywhere: a daemon
    thread polls `os.getppid()` and exits the process when the parent has gone (reparented to init or a
    subreaper). Exits at once if the parent already died before this call.
    """
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):  # no usable libc: the watchdog below still covers it
            pass
    if os.getppid() != parent_pid:
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent_pid,), name="travdata-parent-watchdog", daemon=True).start()


def _init_worker(parent_pid: int, queue: Any, initializer: Callable[[], None] | None) -> None:
    global _queue
    die_with_parent(parent_pid)
    _queue = queue
    if initializer is not None:
        initializer()


def worker_queue() -> Any:
    """In a `ParentBoundPool` worker: the queue whose items the parent's `drain()` returns (`put(item)`)."""
    if _queue is None:
        raise RuntimeError("worker_queue() is only available inside a ParentBoundPool worker")
    return _queue


class ParentBoundPool:
    """A process pool (spawn start method) whose workers die with this process, with a queue back from them.

    Use as a context manager; `submit(fn, *args)` as for ProcessPoolExecutor; inside a job,
    `worker_queue().put(item)` sends a small picklable item that the parent's `drain()` returns. Puts go
    straight to the pipe (no feeder thread), so a finished job has nothing left to flush and shutting the pool
    down cannot hang on a full pipe; keep draining while jobs run.
    """

    def __init__(self, workers: int, initializer: Callable[[], None] | None = None) -> None:
        if workers < 1:
            raise ConfigError(f"--workers must be at least 1, got {workers}")
        ctx = mp.get_context("spawn")  # torch, MuJoCo and encoder state must not be forked
        self._queue = ctx.SimpleQueue()
        self._pool = ProcessPoolExecutor(
            max_workers=workers, mp_context=ctx, initializer=_init_worker,
            initargs=(os.getpid(), self._queue, initializer),
        )

    def submit(self, fn: Callable[..., Any], *args: Any) -> Future:
        """Schedule `fn(*args)` on a worker."""
        return self._pool.submit(fn, *args)

    def drain(self) -> list[Any]:
        """Every item the workers have put since the last call (never blocks)."""
        items = []
        while not self._queue.empty():
            items.append(self._queue.get())
        return items

    def __enter__(self) -> ParentBoundPool:
        return self

    def __exit__(self, exc_type: object, *rest: object) -> None:
        if exc_type is not None:
            # Leaving on an error or Ctrl-C: stop the running jobs too, instead of waiting for them to finish.
            # ProcessPoolExecutor has no public way to do that before Python 3.14 (terminate_workers).
            processes = getattr(self._pool, "_processes", None) or {}
            for process in list(processes.values()):
                process.kill()
        self._pool.shutdown(wait=True, cancel_futures=exc_type is not None)
        self._queue.close()


class _Forward:
    """The progress queue of inline jobs: each item goes to `on_progress` at once."""

    def __init__(self, on_progress: Callable[[Any], None]) -> None:
        self.on_progress = on_progress

    def put(self, item: Any) -> None:
        self.on_progress(item)


def _call_with_queue(fn: Callable[..., Any], job: tuple) -> Any:
    """Pool worker entry point: `fn(*job, queue)` with the queue back to the parent."""
    return fn(*job, worker_queue())


def run_jobs(
    fn: Callable[..., Any],
    jobs: Sequence[tuple],
    executor: str,
    workers: int,
    on_progress: Callable[[Any], None],
    on_done: Callable[[int, Any], None],
    ray_address: str | None = None,
) -> dict[int, Exception]:
    """Run `fn(*job, queue)` for every job with `executor`; return the failures, {job index: exception}.

    `fn` must be a top-level function (pool and Ray workers import it by name); inside it `queue.put(item)` sends a
    small picklable progress item (any picklable value; travdata's callers send frozen dataclasses), which the
    parent hands to `on_progress(item)` (keep them few: on Ray each put is a call to a queue actor). `on_done(index,
    result)` is called in the parent as each job finishes, in the order they finish. process and ray run every job
    to its end and return each failure (an exception `fn` or `on_done` raised) by job index, in order; inline runs
    the jobs one after another in this process and lets the first failure propagate as it is (for debugging).
    Refuses (ConfigError) an unknown executor, `workers` < 1 and, for ray, a missing Ray, before running anything.
    """
    check_executor(executor, workers)
    if executor == "inline":
        queue = _Forward(on_progress)
        for index, job in enumerate(jobs):
            on_done(index, fn(*job, queue))
        return {}
    if not jobs:
        return {}
    if executor == "process":
        return _run_pool(fn, jobs, min(workers, len(jobs)), on_progress, on_done)
    return _run_ray(fn, jobs, workers, on_progress, on_done, ray_address)


def _run_pool(fn, jobs, workers: int, on_progress, on_done) -> dict[int, Exception]:
    failures: dict[int, Exception] = {}
    with ParentBoundPool(workers) as pool:
        pending = {pool.submit(_call_with_queue, fn, job): index for index, job in enumerate(jobs)}
        while pending:
            done, _ = wait(list(pending), timeout=POLL_S, return_when=FIRST_COMPLETED)
            for item in pool.drain():
                on_progress(item)
            for future in done:
                index = pending.pop(future)
                try:
                    on_done(index, future.result())
                except Exception as exc:  # returned by job index; the caller words the error
                    failures[index] = exc
        for item in pool.drain():
            on_progress(item)
    return dict(sorted(failures.items()))


def _run_ray(fn, jobs, workers: int, on_progress, on_done, ray_address: str | None) -> dict[int, Exception]:
    try:
        import ray  # an optional extra, imported only when asked for
        from ray.util.queue import Queue
    except ImportError as exc:
        raise ConfigError("--executor ray needs Ray: pip install 'travdata[ray]'") from exc
    started = not ray.is_initialized()
    if started:
        if ray_address:
            ray.init(address=ray_address, log_to_driver=False)
        else:
            ray.init(num_cpus=workers, include_dashboard=False, log_to_driver=False)
    try:
        queue = Queue()
        remote = ray.remote(num_cpus=1)(fn)
        pending = {remote.remote(*job, queue): index for index, job in enumerate(jobs)}
        failures: dict[int, Exception] = {}
        while pending:
            done, _ = ray.wait(list(pending), num_returns=1, timeout=POLL_S)
            while not queue.empty():
                on_progress(queue.get())
            for ref in done:
                index = pending.pop(ref)
                try:
                    on_done(index, ray.get(ref))
                except Exception as exc:  # Ray re-raises the worker's error (as a subclass of its type)
                    failures[index] = exc
        while not queue.empty():
            on_progress(queue.get())
        return dict(sorted(failures.items()))
    finally:
        if started:
            ray.shutdown()


__all__ = ["EXECUTORS", "ParentBoundPool", "check_executor", "die_with_parent", "run_jobs", "worker_queue"]
