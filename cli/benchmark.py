"""`travdata benchmark ...`: train and score the planners of the paper's studies in MuJoCo."""

from __future__ import annotations

import os
from enum import StrEnum
from pathlib import Path

import typer
from travdata.cli.convert import Executor

app = typer.Typer(
    help="Train RLPD, SAC, SAC+BC and BC on the same data in MuJoCo scenes and report the paper's metrics.",
    no_args_is_help=True,
)


# Values of travdata.eval.benchmark PROFILES and STUDIES (+ all), written out so `travdata --help` does not import
# the benchmark; tests/cli/test_cli_benchmark.py checks that they stay equal.
class Profile(StrEnum):
    """Shipped benchmark profiles."""

    QUICK = "quick"
    PAPER = "paper"
    TINY = "tiny"


class Study(StrEnum):
    """The paper's studies, or all of them."""

    METHODS = "methods"
    ESTIMATOR = "estimator"
    INPUTS = "inputs"
    DATA = "data"
    ALL = "all"


@app.callback()
def _group() -> None:
    """Benchmarks of the paper's simulation studies."""


@app.command("methods")
def methods_cmd(
    study: Study = typer.Option(Study.METHODS, "--study", help="methods | estimator | inputs | data | all."),
    seeds: int = typer.Option(1, "--seeds", min=1, help="Learner seeds per study arm (0..N-1)."),
    profile: Profile = typer.Option(
        Profile.QUICK, "--profile", help="quick (2 CPU cores, minutes) | paper (the paper's budgets) | tiny (CI smoke)."
    ),
    out: Path = typer.Option(
        Path("runs/benchmark"),
        "--out",
        "-o",
        help="Output folder; rerunning with the same folder resumes and reuses finished stages and runs.",
    ),
    executor: Executor = typer.Option(Executor.PROCESS, "--executor", help="process (local pool) | ray | inline."),
    workers: int = typer.Option(2, "--workers", min=1, help="Runs in parallel."),
    ray_address: str | None = typer.Option(
        None, "--ray-address", help="Ray cluster address (default: start a local Ray)."
    ),
    config: Path | None = typer.Option(
        None, "--config", help="YAML file of profile overrides (schema: schemas/benchmark_config.schema.json)."
    ),
    device: str = typer.Option(
        "cpu", "--device", help="Torch device of the learners, e.g. cuda (the simulation stays on the CPU)."
    ),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Draw progress bars."),
) -> None:
    """Run the paper's pipeline end to end: depth planner, recorded/converted/relabelled data, learners, test scenes.

    Writes OUT/results.json (schema benchmark_results), OUT/report.md (tables with the paper's figures and
    orderings), learning-curve and trajectory PNGs. Stages and runs are content-addressed under OUT, so an
    interrupted benchmark resumes and added seeds reuse everything else.
    """
    os.environ.setdefault("TQDM_DISABLE", "1")  # lerobot's per-file bars would bury ours
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn
    from travdata.cli.line_progress import make_progress

    from travdata.eval.benchmark import BenchmarkConfig, run_benchmark
    from travdata.eval.benchmark.profile import load_profile

    study, executor = Study(study).value, Executor(executor).value
    prof = load_profile(Profile(profile).value, config)
    import torch

    check_device(device)
    torch.set_num_threads(1)
    cfg = BenchmarkConfig(
        out=out,
        profile=prof,
        study=study,
        seeds=seeds,
        executor=executor,
        workers=workers,
        ray_address=ray_address,
        device=device,
    )
    console = Console(markup=False, emoji=False, highlight=False)  # paths are the user's; print them as given
    if progress:
        columns = (TextColumn("{task.description}", markup=False), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
        with make_progress(console, columns) as bars:
            doc = run_benchmark(cfg, bars)
    else:
        doc = run_benchmark(cfg)
    console.print(
        f"{len(doc['runs'])} runs in {doc['wall_s'] / 60:.1f} min; wrote {out / 'results.json'}, "
        f"{out / 'report.md'} and the PNGs"
    )


def check_device(device: str) -> None:
    """Refuse a torch device that does not parse or is not present, before any stage starts."""
    import torch

    from travdata.errors import ConfigError

    try:
        parsed = torch.device(device)
    except (RuntimeError, ValueError) as err:
        raise ConfigError(f"--device {device!r} is not a torch device ({err}); use cpu, cuda or cuda:N") from err
    if parsed.type == "cuda" and not torch.cuda.is_available():
        raise ConfigError(f"--device {device!r}: torch sees no CUDA device on this machine; use --device cpu")
