"""`travdata benchmark methods` options: --device reaches the benchmark and is checked; progress lines in logs."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import torch
from rich.console import Console
from travdata.cli import benchmark as cli_benchmark
from travdata.cli.app import app
from travdata.cli.line_progress import LineProgress
from typer.testing import CliRunner

import travdata.eval.benchmark as benchmark
from travdata.eval.benchmark import executors
from travdata.eval.benchmark.stats import claims

runner = CliRunner()


def _fake_benchmark(seen: list) -> Any:
    def run(config: Any, progress: Any = None) -> dict:
        seen.append((config, progress))
        if progress is not None:
            task = progress.add_task("stage 2: depth planner", total=20)
            for _ in range(20):
                progress.advance(task)
        return {"runs": [], "wall_s": 0.0}

    return run


def test_device_option_reaches_the_benchmark_and_logs_get_progress_lines(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    seen: list = []
    monkeypatch.setattr(benchmark, "run_benchmark", _fake_benchmark(seen))
    args = ["benchmark", "methods", "--profile", "tiny", "--out", str(tmp_path), "--device", "cpu:0"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    (config, progress), = seen
    assert config.device == "cpu:0"
    assert isinstance(progress, LineProgress)  # CliRunner's stdout is not a terminal
    lines = [line for line in result.output.splitlines() if line.startswith("stage 2: depth planner")]
    assert lines[0].startswith("stage 2: depth planner: 0% (0/20") and "100% (20/20" in lines[-1]
    assert len(lines) == 11  # one per tenth, not one per step


@pytest.mark.parametrize("device", ["gpu7", pytest.param("cuda", marks=pytest.mark.skipif(
    torch.cuda.is_available(), reason="this machine has CUDA"))])
def test_unusable_device_is_refused_before_any_stage(tmp_path: Path, device: str) -> None:
    out = tmp_path / "bench"
    result = subprocess.run(
        [sys.executable, "-m", "travdata.cli.app", "benchmark", "methods", "--profile", "tiny", "--out", str(out),
         "--device", device],
        capture_output=True, text=True, timeout=300,
    )
    assert result.returncode == 2, result.stderr
    assert f"--device '{device}'" in result.stderr and "Traceback" not in result.stderr
    assert not out.exists()


def test_line_progress_reports_each_tenth_once_and_follows_updates() -> None:
    console = Console(record=True, width=200, force_terminal=False)
    bars = LineProgress(console)
    task = bars.add_task("  run a", total=None)
    bars.update(task, total=200, completed=0)
    for _ in range(199):
        bars.advance(task)
    bars.update(task, completed=200)
    text = console.export_text()
    assert [line.split(":")[1].split("%")[0].strip() for line in text.splitlines()] == [
        str(10 * k) for k in range(11)
    ]
    assert bars.tasks[task].total == 200 and bars.tasks[task].completed == 200


@pytest.mark.parametrize(
    ("choices", "library"),
    [
        (cli_benchmark.Profile, set(benchmark.PROFILES)),
        (cli_benchmark.Study, {*benchmark.STUDIES, "all"}),
        (cli_benchmark.Executor, set(executors.EXECUTORS)),
        (cli_benchmark.SeedTest, set(claims.TESTS)),
    ],
)
def test_option_choices_are_the_library_values(choices, library: set[str]) -> None:
    assert {c.value for c in choices} == library


def test_config_overrides_reach_the_profile(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list = []
    monkeypatch.setattr(benchmark, "run_benchmark", _fake_benchmark(seen))
    config = tmp_path / "bench.yaml"
    config.write_text("online_steps: 7\nhidden: [8, 8]\n")
    args = ["benchmark", "methods", "--profile", "tiny", "--out", str(tmp_path / "b"), "--config", str(config),
            "--no-progress"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    (config_seen, _), = seen
    assert config_seen.profile.online_steps == 7 and config_seen.profile.hidden == (8, 8)
    assert config_seen.profile.name == "tiny"


@pytest.mark.parametrize("flags", [[], ["--controls", "--reseed-stages", "--test", "t"]])
def test_statistics_options_reach_the_benchmark_config(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                       flags: list[str]) -> None:
    seen: list = []
    monkeypatch.setattr(benchmark, "run_benchmark", _fake_benchmark(seen))
    args = ["benchmark", "methods", "--profile", "tiny", "--out", str(tmp_path / "b"), "--no-progress", *flags]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    (config, _), = seen
    assert (config.controls, config.reseed_stages, config.test) == ((True, True, "t") if flags else
                                                                   (False, False, "permutation"))
