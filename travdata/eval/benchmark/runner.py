"""`run_benchmark`: Stage 2, Stage 3 and the Stage-4 runs of the chosen studies, resumable, with progress.

Shared stages are built once in the driver (content-addressed under OUT/stages); the runs (cell x seed)
go to the executor; each finished run leaves OUT/runs/<run id>/result.json (and its TensorBoard events),
which a rerun reuses. At the end OUT/results.json (validated against schemas/benchmark_results.schema.json:
the paired evaluation design, every run's per-goal episodes, the statistics of `stats.summarise` with a test,
a power line and a verdict per paper claim, package versions, machine and commit), OUT/report.md and the PNGs
are written from every run result of the chosen studies. Statistics are recomputed from the stored episodes
on every call, so a changed metric or test needs no retraining.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from travdata.errors import ConfigError
from travdata.eval.benchmark.depth_planner import stage_key as depth_stage_key
from travdata.eval.benchmark.depth_planner import train_depth_planner
from travdata.eval.benchmark.evaluation import evaluation_design, missing_metrics
from travdata.eval.benchmark.executors import execute
from travdata.eval.benchmark.offline_data import OfflineData
from travdata.eval.benchmark.profile import BenchmarkProfile
from travdata.eval.benchmark.progress import ProgressEvent
from travdata.eval.benchmark.report import write_report
from travdata.eval.benchmark.run_spec import RunSpec
from travdata.eval.benchmark.runs import RESULT_FILE, TENSORBOARD_RUN_DIR, run_budget, write_tensorboard
from travdata.eval.benchmark.stats import StatsSettings, summarise
from travdata.eval.benchmark.store import StageStore
from travdata.eval.benchmark.studies import expand, study_cells
from travdata.io.provenance import PROVENANCE_KEY, current_provenance
from travdata.io.provenance import package_versions as installed_versions
from travdata.io.worker_pool import check_executor
from travdata.schemas import validate
from travdata.sim.planner_env import PLANNER_HZ

RESULTS_FILE = "results.json"
REPORT_FILE = "report.md"
RESULTS_FORMAT = "travdata.benchmark_results/2"
RESULTS_SCHEMA = "https://travdata.dev/schemas/benchmark_results.schema.json"
"""The `$schema` of results.json (schemas/benchmark_results.schema.json's $id)."""
VERSIONED_PACKAGES = (
    "travdata",
    "torch",
    "mujoco",
    "lerobot",
    "gymnasium",
    "rosbags",
    "mcap",
    "numpy",
    "scipy",
    "rliable",
    "tensorboard",
)
"""Packages whose installed versions results.json records."""
SEED_TESTS = ("permutation", "t")
"""Seed-level tests the statistics offer (stats.claims.TESTS, repeated so the CLI path imports no scipy)."""
TENSORBOARD_DIR = "tensorboard"
"""OUT/tensorboard/depth_planner: Stage 2's curve as TensorBoard events (each run has its own)."""
HEAVIEST_FIRST = ("rlpd", "rlpd_no_offline", "sac_rlpd_critic", "sac_bc", "sac", "bc")
"""Methods by the CPU time one run takes (bench/agents.py: RLPD's UTD-20 updates cost most, BC least)."""


@dataclass(frozen=True)
class BenchmarkConfig:
    """One `travdata benchmark methods` invocation."""

    out: Path
    """Output folder (stages, runs, results.json, report.md, PNGs)."""
    profile: BenchmarkProfile
    study: str = "methods"
    """methods | estimator | inputs | data | all."""
    seeds: int = 1
    """Learner seeds per cell (0 .. seeds-1)."""
    executor: str = "process"
    """process (local pool) | ray | inline."""
    workers: int = 2
    """Parallel runs."""
    ray_address: str | None = None
    device: str = "cpu"
    """Torch device of the learners (cuda where a GPU is available; simulation stays on the CPU)."""
    stage_seed: int = 0
    """Seed of the depth planner and the recordings (shared by all runs)."""
    controls: bool = False
    """Add the control arms (studies.CONTROL_METHODS) to the methods study; the paper's arms stay as they are."""
    reseed_stages: bool = False
    """Give each learner seed its own Stages 2-3 (seed stage_seed + learner seed: the depth planner and its
    demonstrations, and the human stand-in's noise seeds, offline_data.log_plan): the CIs then cover the
    demonstrations' variation too, at one Stage 2 and Stage 3 per seed. Learner seed 0 keeps the shared stages."""
    test: str = "permutation"
    """Seed-level test of the paper's claims: permutation (exact sign flips) | t (see stats.StatsSettings)."""
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        # Refused here, before Stages 2-3 run, not when the runs are handed to the executor minutes later.
        check_executor(self.executor, self.workers)
        if self.test not in SEED_TESTS:
            raise ConfigError(f"benchmark test {self.test!r} is not one of {SEED_TESTS}; use permutation or t")


def package_versions() -> dict[str, str]:
    """Installed version of every package of VERSIONED_PACKAGES ('unknown' where not installed), and Python's.

    results.json's `versions` block (kept for report.md and older readers; `provenance` holds the same facts in
    the form every travdata output shares)."""
    prov = current_provenance()
    found = {name: version or "unknown" for name, version in installed_versions(VERSIONED_PACKAGES).items()}
    return {**found, "travdata": prov.travdata_version, "python": prov.python}


def machine_info() -> dict[str, Any]:
    """Platform, processor, CPU count and memory of this machine (travdata.io.provenance), and its load now."""
    machine = current_provenance().to_dict()["machine"]
    return {**machine, "load_avg": list(os.getloadavg()) if hasattr(os, "getloadavg") else None}


def provenance_fields() -> dict[str, Any]:
    """results.json's provenance: the shared `provenance` record, and the fields read before it existed
    (`travdata_version`, `versions`, `git_commit`, `machine`: report.md reads them)."""
    prov = current_provenance()
    return {
        "travdata_version": prov.travdata_version,
        "versions": package_versions(),
        "git_commit": prov.git_commit,
        PROVENANCE_KEY: prov.to_dict(),
        "machine": machine_info(),
    }


def finite_json(value: Any) -> Any:
    """`value` with every non-finite float replaced by None (JSON has no NaN or infinity)."""
    if isinstance(value, dict):
        return {k: finite_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [finite_json(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def run_benchmark(config: BenchmarkConfig, progress: Any = None) -> dict[str, Any]:
    """Run (or resume) the benchmark; returns the results document (also written to OUT/results.json).

    `progress` is an optional rich.progress.Progress to draw bars on (each Stage-4 run's bar follows the
    ProgressEvents the run sends).
    """
    t0 = time.perf_counter()
    profile = config.profile
    out = Path(config.out)
    out.mkdir(parents=True, exist_ok=True)
    store = StageStore(out / "stages")
    bars = _Bars(progress)

    cells = [
        (c, s)
        for study in expand(config.study)
        for c in study_cells(study, config.controls)
        for s in range(config.seeds)
    ]
    needed = sorted({(c.source, c.estimator) for c, _ in cells})
    # Stages 2 and 3 once per stage seed: one shared by every learner seed, or one per learner seed.
    built = {
        ss: _build_stages(config, store, bars, ss, needed)
        for ss in sorted({stage_seed_of(config, s) for s in range(config.seeds)})
    }

    # Stage 4: the runs.
    runs: dict[str, RunSpec] = {}
    membership: dict[str, list[dict[str, str]]] = {}
    for cell, seed in cells:
        stages = built[stage_seed_of(config, seed)]
        spec = RunSpec.build(
            cell,
            seed,
            profile,
            stages.prepared[(cell.source, cell.estimator)],
            stages.data.embeddings_key(cell.source, cell.estimator),
            device=config.device,
        )
        runs.setdefault(spec.run_id, spec)
        membership.setdefault(spec.run_id, []).append({"study": cell.study, "arm": cell.arm})
    results: dict[str, dict[str, Any]] = {}
    jobs: list[tuple[RunSpec, str]] = []
    for run_id, spec in runs.items():
        path = out / "runs" / run_id / RESULT_FILE
        if path.exists():
            results[run_id] = json.loads(path.read_text())
        else:
            jobs.append((spec, str(path.parent)))
    # Longest first, so the last runs to start are short ones and the pool's workers finish close together.
    jobs.sort(key=lambda job: HEAVIEST_FIRST.index(job[0].method))
    overall = bars.add(f"stage 4: runs ({len(results)} reused)", len(runs), completed=len(results))
    run_tasks = {spec.run_id: bars.add(f"  {spec.label}", run_budget(spec)) for spec, _ in jobs}

    def on_progress(event: ProgressEvent) -> None:
        run_tasks[event.run_id].update(event.completed, event.total)

    def on_done(result: dict[str, Any]) -> None:
        results[result["run_id"]] = result
        run_tasks[result["run_id"]].finish()
        overall.step()

    execute(jobs, config.executor, config.workers, on_progress, on_done, config.ray_address)
    for run_id, result in results.items():
        tb = out / "runs" / run_id / TENSORBOARD_RUN_DIR
        if not tb.exists():  # a run stored before TensorBoard logging: its curve is in result.json
            write_tensorboard(result, tb)
    for ss, stages in built.items():
        name = "depth_planner" if ss == config.stage_seed else f"depth_planner_stage_seed{ss}"
        if not (out / TENSORBOARD_DIR / name).exists():
            curve = stages.depth_marker["extra"]["curve"]
            write_tensorboard({"curve": curve, "spec": {"method": "sac"}}, out / TENSORBOARD_DIR / name)

    doc = {
        "$schema": RESULTS_SCHEMA,
        "format": RESULTS_FORMAT,
        **provenance_fields(),
        "created_unix_s": time.time(),
        "study": config.study,
        "seeds": config.seeds,
        "executor": config.executor,
        "device": config.device,
        "stage_seed": config.stage_seed,
        "profile": profile.to_dict(),
        "wall_s": time.perf_counter() - t0,
        "reseed_stages": config.reseed_stages,
        "stages": {
            **_stage_info(store, built[config.stage_seed], needed),
            "per_stage_seed": {
                str(ss): _stage_info(store, stages, needed) for ss, stages in built.items() if ss != config.stage_seed
            },
        },
        "evaluation": evaluation_design(profile),
        "runs": [{**results[rid], "cells": membership[rid]} for rid in runs],
    }
    doc["statistics"] = {**summarise(doc, StatsSettings(test=config.test)), "notes": missing_metrics(doc)}
    doc = finite_json(doc)
    validate(doc, "benchmark_results", f"{out / RESULTS_FILE}")
    tmp = out / (RESULTS_FILE + ".tmp")
    tmp.write_text(json.dumps(doc, allow_nan=False))
    tmp.replace(out / RESULTS_FILE)
    write_report(doc, out)
    return doc


def stage_seed_of(config: BenchmarkConfig, learner_seed: int) -> int:
    """The seed of the Stages 2-3 a learner seed's runs use: `stage_seed`, or `stage_seed + learner_seed`
    with `reseed_stages` (so learner seed 0 keeps the shared stages and reuses their runs)."""
    return config.stage_seed + learner_seed if config.reseed_stages else config.stage_seed


@dataclass(frozen=True)
class _Stages:
    """Stages 2 and 3 built from one stage seed."""

    depth_key: dict[str, Any]
    depth_dir: Path
    depth_marker: dict[str, Any]
    data: OfflineData
    """Stage 3 of this stage seed."""
    prepared: dict[tuple[str, str], dict[str, str]]
    """(source, estimator) -> the paths a run of that data cell needs."""


def _build_stages(
    config: BenchmarkConfig, store: StageStore, bars: _Bars, stage_seed: int, needed: list[tuple[str, str]]
) -> _Stages:
    """Stage 2 (the depth planner) and Stage 3 (record, convert, relabel, embed each data cell) of one seed."""
    profile = config.profile
    tag = "" if stage_seed == config.stage_seed else f" (stage seed {stage_seed})"
    depth_key = depth_stage_key(profile, stage_seed)
    task = bars.add(
        f"stage 2: depth planner{tag}",
        profile.depth_steps + profile.curve_points * round(profile.curve_episode_s * PLANNER_HZ),
        done=store.done("depth_planner", depth_key),
    )
    depth_resume = store.resume_path("depth_planner", depth_key)
    depth_dir, depth_marker = store.run(
        "depth_planner",
        depth_key,
        lambda o: train_depth_planner(o, profile, stage_seed, task.step, config.device, depth_resume),
    )
    shutil.rmtree(depth_resume, ignore_errors=True)
    task.finish()
    data = OfflineData(store, profile, depth_key, depth_dir)
    task = bars.add(
        f"stage 3: record logs{tag}", profile.human_logs + profile.depth_logs, done=store.done("logs", data.logs_key)
    )
    data.logs(task.step)
    task.finish()
    task = bars.add(f"stage 3: convert, relabel, embed{tag}", len(needed))
    prepared = {}
    for source, est in needed:
        prepared[(source, est)] = data.prepare(source, est)
        task.step()
    task.finish()
    return _Stages(depth_key, depth_dir, depth_marker, data, prepared)


def _stage_info(store: StageStore, stages: _Stages, needed: list[tuple[str, str]]) -> dict[str, Any]:
    data = stages.data
    return {
        "depth_planner": {
            "path": str(stages.depth_dir),
            "seconds": stages.depth_marker["seconds"],
            "curve": stages.depth_marker["extra"]["curve"],
        },
        "logs": store.info("logs", data.logs_key)["extra"]["logs"],
        "relabelled": {
            f"{src}/{est}": store.info("relabel", data.relabelled_key(src, est))["extra"]["summary"]
            for src, est in needed
        },
    }


class _Task:
    def __init__(self, bars: _Bars, task_id: Any) -> None:
        self.bars, self.task_id = bars, task_id

    def step(self, n: int = 1) -> None:
        if self.bars.progress is not None:
            self.bars.progress.advance(self.task_id, n)

    def update(self, completed: int, total: int) -> None:
        if self.bars.progress is not None:
            self.bars.progress.update(self.task_id, completed=completed, total=total)

    def finish(self) -> None:
        if self.bars.progress is not None:
            total = self.bars.progress.tasks[self.task_id].total or 0
            self.bars.progress.update(self.task_id, completed=total)


class _Bars:
    """Progress bars on an optional rich Progress (a no-op without one)."""

    def __init__(self, progress: Any) -> None:
        self.progress = progress

    def add(self, label: str, total: int, done: bool = False, completed: int = 0) -> _Task:
        if self.progress is None:
            return _Task(self, None)
        task_id = self.progress.add_task(label, total=total, completed=total if done else completed)
        return _Task(self, task_id)


__all__ = [
    "REPORT_FILE",
    "RESULTS_FILE",
    "RESULTS_FORMAT",
    "RESULTS_SCHEMA",
    "BenchmarkConfig",
    "finite_json",
    "machine_info",
    "package_versions",
    "provenance_fields",
    "run_benchmark",
]
