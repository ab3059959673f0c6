"""Converting many logs into one dataset: parallel workers, one merge, nothing half-written on failure.

Each log is converted into its own LeRobot dataset inside a temporary folder next to the output (a process
pool by default, or Ray for a fleet's logs); lerobot's aggregate_datasets merges them; the merged folder is
renamed to the output path only when everything succeeded. Every option and the output path are checked
before any work starts (`travdata.io.output_dir`: `--overwrite` replaces only a dataset, never an input).

The staging folder is `.<out name>.partial-<pid>-<random>` beside the output. A failed conversion removes it
(and any parent folders it created); a killed one cannot, so the next conversion into the same output removes
the staging folders whose owning process no longer exists.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Literal

from travdata.errors import ConfigError, TravdataError
from travdata.io.convert.convert_log import ConvertOptions, LogSummary, convert_log
from travdata.io.convert.mapping import TopicMapping
from travdata.io.features import STATE
from travdata.io.logs.open_log import LogFiles
from travdata.io.output_dir import (
    check_output_dir,
    make_parents,
    new_staging_dir,
    remove_empty,
    remove_stale_staging,
    replace_folder,
)
from travdata.io.provenance import PROVENANCE_KEY, current_provenance
from travdata.io.worker_pool import EXECUTORS, check_executor, run_jobs

PROGRESS_PERIOD_S = 0.1
"""Longest a worker holds back the count of messages it has read before reporting it."""
META_FILE = "meta/travdata.json"
"""Where the provenance of a converted dataset is recorded (source files, mapping, travdata.io.provenance)."""


@dataclass(frozen=True)
class LogProgress:
    """One progress report of one log's conversion, sent from its worker to the caller's `progress` callback."""

    log_index: int
    """Which log: its index in the `logs` given to `convert_logs`."""
    kind: Literal["total", "advance", "done"]
    """total: the log holds `count` messages to read; advance: `count` more were read; done: converted."""
    count: int


@dataclass
class ConversionResult:
    """What `convert_logs` produced."""

    out_dir: Path
    summaries: list[LogSummary]
    failed: dict[str, str] = field(default_factory=dict)
    """Log path (absolute; a split log's folder) -> error message, for logs skipped with skip_bad."""
    seconds: float = 0.0


def quiet_encoders() -> None:
    """Keep the video encoders' banners off the terminal (errors still show)."""
    os.environ.setdefault("SVT_LOG", "1")
    try:  # lazy: PyAV and datasets (~2.5 s with pyarrow, pandas) come with lerobot; loaded once a conversion starts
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
    """Callbacks a worker uses to report progress (to a queue in another process, or directly).

    Advances are summed and sent at most every PROGRESS_PERIOD_S (and by `flush`): one put per message would be
    one pipe write per message on the pool, and one queue-actor call per message on Ray.
    """

    def __init__(self, index: int, queue) -> None:
        self.index, self.queue = index, queue
        self.unsent, self.sent_s = 0, time.monotonic()

    def total(self, n: int) -> None:
        self.queue.put(LogProgress(self.index, "total", n))

    def advance(self, n: int) -> None:
        self.unsent += n
        if time.monotonic() - self.sent_s >= PROGRESS_PERIOD_S:
            self.flush()

    def flush(self) -> None:
        if self.unsent:
            self.queue.put(LogProgress(self.index, "advance", self.unsent))
        self.unsent, self.sent_s = 0, time.monotonic()


def _convert_one(index: int, log: LogFiles, mapping: TopicMapping, options: ConvertOptions, part_dir: str,
                 queue) -> tuple[int, LogSummary | None, TravdataError | None]:
    """Worker entry point: convert one log, return (index, summary, error)."""
    quiet_encoders()
    progress = _Progress(index, queue)
    try:
        summary = convert_log(log, mapping, options, Path(part_dir), f"local/part{index}",
                              on_message=progress.advance, total_fn=progress.total)
        progress.flush()
        return index, summary, None
    except TravdataError as exc:
        shutil.rmtree(part_dir, ignore_errors=True)
        # The cause is added only when the message does not already say it (decode errors are quoted in full).
        said = exc.__cause__ is None or str(exc.__cause__) in str(exc)
        cause = "" if said else f" ({type(exc.__cause__).__name__}: {exc.__cause__})"
        return index, None, type(exc)(f"{exc}{cause}")


def log_key(log: LogFiles) -> str:
    """The key of `log` in `ConversionResult.failed`: its absolute path (a split log's folder), never its name."""
    first = log.files[0]
    return str((first if len(log.files) == 1 else first.parent).absolute())


def convert_logs(logs: Sequence[LogFiles], out_dir: Path, mapping: TopicMapping, options: ConvertOptions,
                 workers: int = 1, executor: str = "process", skip_bad: bool = False,
                 progress: Callable[[LogProgress], None] | None = None, overwrite: bool = False,
                 ray_address: str | None = None) -> ConversionResult:
    """Convert `logs` into one LeRobot dataset at `out_dir`.

    `progress` receives each log's LogProgress reports: its total, its advances and, once it is converted,
    'done'. Raises the first log's error unless `skip_bad`, in which case bad logs are listed in the result
    (keyed by `log_key`) and the good ones merged. Before any work, refuses (ConfigError)
    an unknown executor, `workers` < 1, and an `out_dir` that `check_output_dir` refuses: one that is, holds
    or lies inside a log, or that exists and is not a dataset (or exists at all without `overwrite`). An
    existing dataset is replaced only once the new one is complete. On failure nothing is left behind: no
    staging folder and no parent folder it created.
    """
    check_executor(executor, workers)
    if not logs:
        raise ConfigError("no logs given")
    out_dir = Path(out_dir)
    inputs = [f for log in logs for f in log.files]
    check_output_dir(out_dir, inputs, overwrite)
    created = make_parents(out_dir.parent)
    remove_stale_staging(out_dir)
    quiet_encoders()
    started = time.perf_counter()
    staging = new_staging_dir(out_dir)
    done = False
    try:
        results = _run_all(logs, mapping, options, staging, workers, executor, progress, ray_address)
        summaries: list[LogSummary] = []
        failed: dict[str, str] = {}
        for index, summary, error in sorted(results, key=lambda r: r[0]):
            if error is not None:
                if not skip_bad:
                    raise error
                failed[log_key(logs[index])] = str(error)
            else:
                summaries.append(summary)
        if not summaries:
            raise TravdataError(f"no log could be converted ({len(failed)} bad): "
                                + "; ".join(f"{k}: {v}" for k, v in failed.items()))
        _check_same_features(summaries)
        final = staging / "dataset"
        parts = [staging / f"part{i}" for i, s, e in sorted(results, key=lambda r: r[0]) if e is None]
        if len(parts) == 1:
            parts[0].rename(final)
        else:
            # lazy: lerobot loads torch (seconds); with a process pool the parent needs it only to merge several logs
            from lerobot.datasets.aggregate import aggregate_datasets

            os.environ.setdefault("TQDM_DISABLE", "1")
            aggregate_datasets(repo_ids=[f"local/{p.name}" for p in parts], aggr_repo_id=f"local/{out_dir.name}",
                               roots=parts, aggr_root=final)
        _write_provenance(final, summaries, failed, mapping, options)
        _replace(final, out_dir, inputs, overwrite, staging / "replaced")
        done = True
    finally:
        shutil.rmtree(staging, ignore_errors=True)
        if not done:
            remove_empty(created)
    return ConversionResult(out_dir, summaries, failed, time.perf_counter() - started)


def _replace(new: Path, out_dir: Path, inputs: list[Path], overwrite: bool, old_place: Path) -> None:
    """Move `new` to `out_dir`; an existing dataset there (checked again now) is moved aside, then dropped."""
    check_output_dir(out_dir, inputs, overwrite)  # the folder may have changed during the conversion
    replace_folder(new, out_dir, old_place)  # old_place is inside the staging folder, which the caller removes


def _run_all(logs, mapping, options, staging: Path, workers: int, executor: str, progress,
             ray_address: str | None) -> list[tuple[int, LogSummary | None, TravdataError | None]]:
    jobs = [(i, log, mapping, options, str(staging / f"part{i}")) for i, log in enumerate(logs)]
    if executor != "ray" and (workers <= 1 or len(jobs) == 1):
        executor = "inline"  # one worker process would only add its start-up time
    results = []

    def on_progress(update: LogProgress) -> None:
        if progress is not None:
            progress(update)

    def on_done(_index: int, result: tuple[int, LogSummary | None, TravdataError | None]) -> None:
        results.append(result)
        on_progress(LogProgress(result[0], "done", 0))

    failures = run_jobs(_convert_one, jobs, executor, workers, on_progress, on_done, ray_address)
    if failures:  # a worker that crashed, not a bad log (those come back as results)
        raise next(iter(failures.values()))
    return results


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
        for feature, calibration in s.camera_info.items():
            if feature in reference.camera_info and calibration != reference.camera_info[feature]:
                differ = sorted(k for k in calibration if calibration.get(k) != reference.camera_info[feature].get(k))
                raise TravdataError(
                    f"logs {reference.log} and {s.log} give {feature} different camera calibrations "
                    f"({', '.join(differ)} differ); convert them separately, or remove that camera's info topic "
                    "from the mapping"
                )


def _write_provenance(root: Path, summaries: list[LogSummary], failed: dict[str, str], mapping: TopicMapping,
                      options: ConvertOptions) -> None:
    provenance = current_provenance().to_dict()
    record = {
        "travdata_version": provenance["travdata_version"],
        PROVENANCE_KEY: provenance,
        "created_unix_s": time.time(),
        "fps": options.fps,
        "depth": {"format": options.depth.fmt, "max_m": options.depth.max_m, "step_m": options.depth.step_m,
                  "invalid_value_m": 0.0},
        "mapping": mapping.to_dict(),
        "state": {"feature": STATE, "layout": summaries[0].state_layout},
        "logs": [asdict(s) for s in summaries],
        "skipped_logs": failed,
    }
    (root / META_FILE).write_text(json.dumps(record, indent=2))


def read_provenance(dataset_root: Path) -> dict:
    """The travdata metadata of a converted dataset.

    LeRobot's dataset tools (delete / split / merge episodes, `lerobot-edit-dataset`) rebuild meta/ from
    LeRobot's own files and do not copy meta/travdata.json, so an edited dataset has none: that is a
    TravdataError saying so (observation.state's layout is still in meta/info.json, in the feature's info).
    """
    path = Path(dataset_root) / META_FILE
    if not path.is_file() and (Path(dataset_root) / "meta" / "info.json").is_file():
        raise TravdataError(
            f"{path}: no travdata conversion record; LeRobot's dataset tools (delete, split, merge) do not copy "
            "meta/travdata.json, so a dataset they wrote has none. Copy it from the dataset it was made from "
            "(its per-log summaries then describe that dataset), or re-convert the logs"
        )
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise TravdataError(f"{path}: cannot read travdata metadata: {exc}") from exc


__all__ = [
    "EXECUTORS", "META_FILE", "ConversionResult", "convert_logs", "log_key", "quiet_encoders", "read_provenance",
    "remove_stale_staging",
]
