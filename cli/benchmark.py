"""`travdata benchmark ...`: train and score the planners of the paper's studies in MuJoCo."""

from __future__ import annotations

import os
from enum import StrEnum
from pathlib import Path

import typer
from travdata.cli.convert import Executor
from travdata.cli.output import print_json, progress_console, quiet_lerobot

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


class SeedTest(StrEnum):
    """Seed-level tests of the paper's claims (travdata.eval.benchmark.stats.claims.TESTS)."""

    PERMUTATION = "permutation"
    T = "t"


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
    controls: bool = typer.Option(
        False, "--controls", help="Add control arms to the methods study: RLPD without offline data, and vanilla SAC "
        "with RLPD's critic (LayerNorm ensemble), so 'offline data' and 'network' are told apart."
    ),
    reseed_stages: bool = typer.Option(
        False, "--reseed-stages", help="Give each learner seed its own depth planner and recordings (seed 0 keeps the "
        "shared ones), so the CIs cover the demonstrations' variation too; costs one Stage 2-3 per seed."
    ),
    test: SeedTest = typer.Option(
        SeedTest.PERMUTATION, "--test", help="Seed-level test per claim (Holm-corrected within a study): permutation "
        "(exact sign flips; needs about 7-10 seeds before any claim can pass Holm) or t (paired t on per-seed means)."
    ),
    progress: bool = typer.Option(True, "--progress/--no-progress", help="Draw progress bars (on stderr)."),
    as_json: bool = typer.Option(
        False, "--json", help="Print the results summary (files, runs, every arm's per-seed metrics) as JSON on stdout."
    ),
) -> None:
    """Run the paper's pipeline end to end: depth planner, recorded/converted/relabelled data, learners, test scenes.

    Writes OUT/results.json (schema benchmark_results), OUT/report.md (tables with the paper's figures and
    orderings), learning-curve and trajectory PNGs. Stages and runs are content-addressed under OUT, so an
    interrupted benchmark resumes and added seeds reuse everything else.
    """
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn
    from travdata.cli.line_progress import make_progress

    with quiet_lerobot():  # lerobot's per-file bars would bury ours; set before torch imports tqdm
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
            controls=controls,
            reseed_stages=reseed_stages,
            test=SeedTest(test).value,
        )
        if progress:
            columns = (TextColumn("{task.description}", markup=False), BarColumn(), MofNCompleteColumn(),
                       TimeElapsedColumn())
            with make_progress(progress_console(as_json), columns) as bars:
                doc = run_benchmark(cfg, bars)
        else:
            doc = run_benchmark(cfg)
    if as_json:
        print_json(results_summary(doc, out))
        return
    console = Console(markup=False, emoji=False, highlight=False)  # paths are the user's; print them as given
    console.print(
        f"{len(doc['runs'])} runs in {doc['wall_s'] / 60:.1f} min; wrote {out / 'results.json'}, "
        f"{out / 'report.md'} and the PNGs"
    )


def results_summary(doc: dict, out: Path) -> dict:
    """What `benchmark methods --json` prints: the files, the run's settings, and study -> arm -> scene ->
    metric -> one value per seed (report.seed_values, the numbers report.md's tables are made of)."""
    from travdata.eval.benchmark.report import seed_values

    return {
        "results_file": out / "results.json",
        "report_file": out / "report.md",
        "study": doc["study"],
        "seeds": doc["seeds"],
        "profile": doc["profile"].get("name"),
        "runs": len(doc["runs"]),
        "wall_s": doc["wall_s"],
        "metrics": seed_values(doc),
    }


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
