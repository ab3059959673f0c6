"""Killing `convert logs --workers 2` with SIGKILL leaves no process behind: workers die with their parent.

The conversion runs as a real subprocess (the console entry point), so the pool, its workers and the
resource tracker are exactly what a user's shell would start. Linux only: processes are found in /proc.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from convert_helpers import sample_log

from travdata.io.convert.sample_log import SampleLogSpec
from travdata.io.worker_pool import ParentBoundPool, worker_queue

pytestmark = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="walks /proc (Linux)")

SPAWNED_WORKER = "spawn_main"
"""In the command line of every process multiprocessing's spawn start method creates (pool workers)."""


def _stat(pid: int) -> tuple[str, int, int] | None:
    """(state, ppid, start time in clock ticks) of `pid`, or None when it no longer exists."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return None
    fields = text[text.rindex(")") + 2:].split()  # the command name may hold spaces and brackets
    return fields[0], int(fields[1]), int(fields[19])


def _descendants(root: int) -> dict[int, int]:
    """pid -> start time of every live process below `root` (children, grandchildren, ...)."""
    children: dict[int, list[tuple[int, int]]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit() and (stat := _stat(int(entry.name))) is not None and stat[0] != "Z":
            children.setdefault(stat[1], []).append((int(entry.name), stat[2]))
    found: dict[int, int] = {}
    stack = [root]
    while stack:
        for pid, started in children.get(stack.pop(), []):
            found[pid] = started
            stack.append(pid)
    return found


def _still_running(processes: dict[int, int]) -> list[int]:
    """The processes of `processes` (pid -> start time) that still run (a reused pid or a zombie does not count)."""
    alive = []
    for pid, started in processes.items():
        stat = _stat(pid)
        if stat is not None and stat[2] == started and stat[0] != "Z":
            alive.append(pid)
    return alive


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def _wait_for_workers(parent: subprocess.Popen, count: int, timeout_s: float) -> dict[int, int]:
    """The parent's descendants once `count` spawned workers run among them."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert parent.poll() is None, f"conversion ended before its workers were seen: {parent.returncode}"
        found = _descendants(parent.pid)
        if sum(SPAWNED_WORKER in _cmdline(pid) for pid in found) >= count:
            return found
        time.sleep(0.05)
    raise AssertionError(f"no {count} workers below pid {parent.pid} within {timeout_s} s")


def _survivors_of_sigkill(command: list[str], workers: int, settle_s: float) -> list[tuple[int, str]]:
    """Start `command`, wait for its `workers` and `settle_s` more, SIGKILL it; what still runs 10 s later.

    Every process of this test is killed before returning, whatever happened.
    """
    parent = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    processes: dict[int, int] = {}
    try:
        _wait_for_workers(parent, workers, timeout_s=60)
        time.sleep(settle_s)
        processes = _descendants(parent.pid)  # workers, the resource tracker, anything they started
        os.kill(parent.pid, signal.SIGKILL)
        parent.wait()
        deadline = time.monotonic() + 10
        while _still_running(processes) and time.monotonic() < deadline:
            time.sleep(0.1)
        return [(pid, _cmdline(pid)) for pid in _still_running(processes)]
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
        for pid in _still_running(processes):
            os.kill(pid, signal.SIGKILL)


def test_sigkill_of_a_two_worker_conversion_leaves_no_process(tmp_path: Path) -> None:
    spec = SampleLogSpec(duration_s=3.0)
    logs = [sample_log(tmp_path, "mcap", spec, name=name) for name in ("a", "b")]
    command = [sys.executable, "-m", "travdata.cli.app", "convert", "logs", *map(str, logs),
               "--out", str(tmp_path / "dataset"), "--workers", "2"]
    # 0.5 s after both workers appear they are importing travdata or converting: the parent is mid-work.
    assert _survivors_of_sigkill(command, workers=2, settle_s=0.5) == []


BUSY_POOL_OWNER = """
import time
from travdata.io.worker_pool import ParentBoundPool
with ParentBoundPool(2) as pool:
    jobs = [pool.submit(time.sleep, 120) for _ in range(2)]
    [job.result() for job in jobs]
"""


def test_sigkill_of_a_pool_owner_kills_workers_busy_in_a_job() -> None:
    """The benchmark's pool is the same ParentBoundPool: workers in the middle of a long job die too."""
    command = [sys.executable, "-c", BUSY_POOL_OWNER]
    assert _survivors_of_sigkill(command, workers=2, settle_s=1.0) == []  # both inside time.sleep(120) by then


def _put_many(job: int, count: int) -> int:
    queue = worker_queue()
    for i in range(count):
        queue.put((job, i))
    return job


def test_pool_delivers_every_progress_item_in_order() -> None:
    """More items than a pipe holds (64 KiB) flow while jobs run, and the pool shuts down without hanging."""
    count = 5000
    received: list[tuple[int, int]] = []
    with ParentBoundPool(2) as pool:
        futures = [pool.submit(_put_many, job, count) for job in range(4)]
        while not all(f.done() for f in futures):
            received += pool.drain()
            time.sleep(0.01)
        received += pool.drain()
        assert [f.result() for f in futures] == [0, 1, 2, 3]
    for job in range(4):
        assert [i for j, i in received if j == job] == list(range(count))
