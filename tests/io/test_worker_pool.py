"""`worker_pool.run_jobs`: the one executor of conversion and the benchmark (inline, process pool)."""

from __future__ import annotations

import pytest

from travdata.errors import ConfigError
from travdata.io.worker_pool import run_jobs


def square_reporting(value: int, queue) -> int:
    """A job: report one progress item, fail on a negative value, return the square."""
    queue.put((value, "seen"))
    if value < 0:
        raise ValueError(f"negative {value}")
    return value * value


@pytest.mark.parametrize("executor", ["inline", "process"])
def test_every_job_runs_reports_progress_and_returns_its_result(executor: str) -> None:
    progress, results = [], {}
    failures = run_jobs(square_reporting, [(v,) for v in range(5)], executor, 2,
                        progress.append, lambda i, r: results.__setitem__(i, r))
    assert failures == {}
    assert results == {i: i * i for i in range(5)}
    assert sorted(progress) == [(v, "seen") for v in range(5)]


def test_the_pool_runs_every_job_and_returns_each_failure_by_index() -> None:
    results = {}
    failures = run_jobs(square_reporting, [(2,), (-1,), (3,), (-4,)], "process", 2,
                        lambda item: None, lambda i, r: results.__setitem__(i, r))
    assert sorted(failures) == [1, 3] and all(isinstance(e, ValueError) for e in failures.values())
    assert "negative -4" in str(failures[3])
    assert results == {0: 4, 2: 9}  # the good jobs still finished


def test_inline_lets_the_first_failure_propagate() -> None:
    with pytest.raises(ValueError, match="negative -1"):
        run_jobs(square_reporting, [(1,), (-1,), (2,)], "inline", 1, lambda item: None, lambda i, r: None)


@pytest.mark.parametrize(("executor", "workers"), [("threads", 2), ("process", 0)])
def test_a_bad_executor_or_worker_count_is_refused_before_anything_runs(executor: str, workers: int) -> None:
    ran = []
    with pytest.raises(ConfigError):
        run_jobs(square_reporting, [(1,)], executor, workers, ran.append, lambda i, r: None)
    assert ran == []
