"""Converting many logs into one dataset: parallel workers, one merge, nothing half-written on failure.

Each log is converted into its own LeRobot dataset inside a temporary folder next to the output (a process
pool by default, or Ray for a fleet's logs); lerobot's aggregate_datasets merges them; the merged folder is
renamed to the output path only when everything succeeded.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

from travdata.errors import ConfigError, TravdataError
from travdata.io.convert_log import ConvertOptions, LogSummary, convert_log
from travdata.io.mapping import TopicMapping
from travdata.io.open_log import LogFiles

META_FILE = "meta/travdata.json"
"""Where the provenance of a converted dataset is recorded (source files, mapping, travdata version)."""
EXECUTORS = ("process", "ray", "inline")


@dataclass
class ConversionResult:
    """What `convert_logs` produced."""

    out_dir: Path
    summaries: list[LogSummary]
    failed: dict[str, str] = field(default_factory=dict)
    """Log name -> error message, for logs skipped with skip_bad."""
    seconds: float = 0.0


def quiet_encoders() -> None:
    """Keep the video encoders' banners off the terminal (errors still show)."""
    os.environ.setdefault("SVT_LOG", "1")
    try:
        import av.logging

        av.logging.set_level(av.logging.ERROR)
        # LeRobot's encoder hands logging back to libav's own stderr printer when it finishes a video
        # (restore_default_callback); libav's threshold then decides, and its default prints muxer notes.
        av.logging.set_libav_level(av.logging.ERROR)
    except ImportError:  # PyAV comes with lerobot; without it there is nothing to quiet
        pass
    try:
        import datasets

        datasets.disable_progress_bars()
    except ImportError:
        pass


class _Progress:
    """Callbacks a worker uses to report progress (to a queue in another process, or directly)."""

    def __init__(self, index: int, queue) -> None:
        self.index, self.queue = index, queue

    def total(self, n: int) -> None:
        self.queue.put((self.index, "total", n))

    def advance(self, n: int) -> None:
        self.queue.put((self.index, "advance", n))


def _convert_one(index: int, log: LogFiles, mapping: TopicMapping, options: ConvertOptions, part_dir: str,
                 queue) -> tuple[int, LogSummary | None, str | None]:
    """Worker entry point: convert one log, return (index, summary, error message)."""
    quiet_encoders()
    progress = _Progress(index, queue) if queue is not None else None
    try:
        summary = convert_log(
            log, mapping, options, Path(part_dir), f"local/part{index}",
            on_message=progress.advance if progress else None, total_fn=progress.total if progress else None,
        )
        return index, summary, None
    except TravdataError as exc:
        shutil.rmtree(part_dir, ignore_errors=True)
        cause = f" ({type(exc.__cause__).__name__}: {exc.__cause__})" if exc.__cause__ else ""
        return index, None, type(exc)(f"{exc}{cause}")


def convert_logs(logs: Sequence[LogFiles], out_dir: Path, mapping: TopicMapping, options: ConvertOptions,
                 workers: int = 1, executor: str = "process", skip_bad: bool = False,
                 progress: Callable[[int, str, int], None] | None = None, overwrite: bool = False,
                 ray_address: str | None = None) -> ConversionResult:
    """Convert `logs` into one LeRobot dataset at `out_dir`.

    `progress(log_index, kind, n)` receives ('total', n) and ('advance', n) events per log. Raises the first
    log's error unless `skip_bad`, in which case bad logs are listed in the result and the good ones merged.
    """
    if executor not in EXECUTORS:
        raise ConfigError(f"unknown executor {executor!r}; choose one of {', '.join(EXECUTORS)}")
    if not logs:
        raise ConfigError("no logs given")
    out_dir = Path(out_dir)
    if out_dir.exists() and not overwrite:
        raise ConfigError(f"{out_dir} already exists; choose another --out or pass --overwrite")
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    quiet_encoders()
    started = time.perf_counter()
    staging = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.partial-", dir=out_dir.parent))
    try:
        results = _run_all(logs, mapping, options, staging, workers, executor, progress, ray_address)
        summaries: list[LogSummary] = []
        failed: dict[str, str] = {}
        for index, summary, error in sorted(results, key=lambda r: r[0]):
            if error is not None:
                if not skip_bad:
                    raise error
                failed[logs[index].name] = str(error)
            else:
                summaries.append(summary)
        if not summaries:
            raise TravdataError("no log could be converted:\n" + "\n".join(f"  {k}: {v}" for k, v in failed.items()))
        _check_same_features(summaries)
        final = staging / "dataset"
        parts = [staging / f"part{i}" for i, s, e in sorted(results, key=lambda r: r[0]) if e is None]
        if len(parts) == 1:
            parts[0].rename(final)
        else:
            from lerobot.datasets.aggregate import aggregate_datasets

            os.environ.setdefault("TQDM_DISABLE", "1")
            aggregate_datasets(repo_ids=[f"local/{p.name}" for p in parts], aggr_repo_id=f"local/{out_dir.name}",
                               roots=parts, aggr_root=final)
        _write_provenance(final, summaries, failed, mapping, options)
        if out_dir.exists():
            shutil.rmtree(out_dir)
        final.rename(out_dir)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return ConversionResult(out_dir, summaries, failed, time.perf_counter() - started)


def _run_all(logs, mapping, options, staging: Path, workers: int, executor: str, progress,
             ray_address: str | None) -> list[tuple[int, LogSummary | None, str | None]]:
    jobs = [(i, log, mapping, options, str(staging / f"part{i}")) for i, log in enumerate(logs)]
    if executor == "ray":
        return _run_ray(jobs, workers, progress, ray_address)
    if executor == "inline" or workers <= 1 or len(jobs) == 1:
        queue = _DirectQueue(progress)
        return [_convert_one(*job, queue) for job in jobs]
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    ctx = mp.get_context("spawn")
    with ctx.Manager() as manager:
        queue = manager.Queue()
        with ProcessPoolExecutor(max_workers=min(workers, len(jobs)), mp_context=ctx) as pool:
            futures = [pool.submit(_convert_one, *job, queue) for job in jobs]
            pending = set(futures)
            while pending:
                _drain(queue, progress)
                pending = {f for f in pending if not f.done()}
                time.sleep(0.05)
            _drain(queue, progress)
            return [f.result() for f in futures]


def _run_ray(jobs, workers: int, progress, ray_address: str | None):
    try:
        import ray
    except ImportError as exc:
        raise ConfigError("--executor ray needs Ray: pip install 'travdata[ray]'") from exc
    started_here = not ray.is_initialized()
    if started_here:
        ray.init(address=ray_address, num_cpus=None if ray_address else max(workers, 1),
                 include_dashboard=False, log_to_driver=False)
    try:
        remote = ray.remote(num_cpus=1)(_convert_one)
        refs = [remote.remote(*job, None) for job in jobs]
        results = []
        for ref in refs:
            result = ray.get(ref)
            if progress is not None:
                progress(result[0], "done", 0)
            results.append(result)
        return results
    finally:
        if started_here:
            ray.shutdown()


class _DirectQueue:
    def __init__(self, progress) -> None:
        self.progress = progress

    def put(self, item: tuple[int, str, int]) -> None:
        if self.progress is not None:
            self.progress(*item)


def _drain(queue, progress) -> None:
    import queue as queue_module

    while True:
        try:
            item = queue.get_nowait()
        except queue_module.Empty:
            return
        if progress is not None:
            progress(*item)


def _check_same_features(summaries: list[LogSummary]) -> None:
    reference = summaries[0]
    for s in summaries[1:]:
        if set(s.features) != set(reference.features):
            only_ref = sorted(set(reference.features) - set(s.features))
            only_s = sorted(set(s.features) - set(reference.features))
            raise TravdataError(
                f"logs {reference.log} and {s.log} give different features (only in {reference.log}: {only_ref}; "
                f"only in {s.log}: {only_s}); disable the optional roles that not every log has in a --mapping file"
            )


def _write_provenance(root: Path, summaries: list[LogSummary], failed: dict[str, str], mapping: TopicMapping,
                      options: ConvertOptions) -> None:
    from travdata import __version__

    record = {
        "travdata_version": __version__,
        "created_unix_s": time.time(),
        "fps": options.fps,
        "depth": {"format": options.depth.fmt, "max_m": options.depth.max_m, "step_m": options.depth.step_m,
                  "invalid_value_m": 0.0},
        "mapping": mapping.to_dict(),
        "logs": [asdict(s) for s in summaries],
        "skipped_logs": failed,
    }
    (root / META_FILE).write_text(json.dumps(record, indent=2))


def read_provenance(dataset_root: Path) -> dict:
    """The travdata metadata of a converted dataset."""
    path = Path(dataset_root) / META_FILE
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise TravdataError(f"{path}: cannot read travdata metadata: {exc}") from exc


__all__ = ["EXECUTORS", "META_FILE", "ConversionResult", "convert_logs", "quiet_encoders", "read_provenance"]
