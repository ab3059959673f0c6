"""Local worker processes that die with their parent, and the executor options both parallel commands share.

`convert logs --workers N` and `benchmark` run their jobs in a process pool. If the parent is killed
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
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any

from travdata.errors import ConfigError

EXECUTORS = ("process", "ray", "inline")
"""process: a local pool of spawned processes; ray: Ray tasks (a local instance or --ray-address); inline: this
process, one job after another (tests, debugging)."""

PR_SET_PDEATHSIG = 1
"""prctl option (linux/prctl.h): the signal this process gets when its parent dies."""
WATCHDOG_PERIOD_S = 0.5
"""How often a worker's watchdog thread checks that its parent is still alive."""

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


__all__ = ["EXECUTORS", "ParentBoundPool", "check_executor", "die_with_parent", "worker_queue"]
