"""`travdata relabel ...`: attach traversability and planner rewards to a LeRobot dataset.

Everything is printed with typer.echo (plain text, never rich markup), so a user's `run[red]` prints as named;
with --json stdout holds one JSON document and progress moves to stderr (cli/output.py).
"""

from __future__ import annotations

from enum import StrEnum
from pathlib import Path

import typer
from travdata.cli.line_progress import phase
from travdata.cli.output import JSON_HELP, print_json, progress_console, quiet_lerobot

from travdata.errors import ConfigError
from travdata.io.output_dir import check_output_dir, check_output_file

app = typer.Typer(
    help="Run the frozen critic-based traversability estimator over a dataset and write a relabelled copy.",
    no_args_is_help=True,
)


# Values of travdata.label.estimator_file.INFERENCE_MODES, written out so `travdata --help` does not import the
# estimator (torch); tests/cli/test_cli_choices.py checks that they stay equal.
class Inference(StrEnum):
    """How the MC-dropout passes are computed."""

    NAIVE = "naive"
    TRUNK_ONCE = "trunk_once"
    TRUNK_SHARED = "trunk_shared"
    CLOSED_FORM = "closed_form"


PLOT_FILES = ("cost_over_time.png", "cost_map.png")
"""The PNGs `relabel plot` writes into --out (travdata.label.plot.plot_relabelled's names; a test checks them)."""


@app.command("rewards")
def rewards_cmd(
    dataset: Path = typer.Argument(..., help="Input LeRobot dataset folder (never modified)."),
    estimator: str = typer.Option(
        ...,
        "--estimator",
        "-e",
        help="Estimator file (.safetensors), 'builtin' (the simulated robot's), or the baselines "
        "'builtin:sysid' / 'builtin:tracking'.",
    ),
    out: Path = typer.Option(
        ..., "--out", "-o", help="Dataset folder to write: new, or an existing dataset with --overwrite; never the "
        "input, inside it or around it."
    ),
    overwrite: bool = typer.Option(
        False, "--overwrite", help="Replace --out if it is a dataset (once the new one is complete); other folders "
        "are never replaced."
    ),
    w_goal: float = typer.Option(0.2, help="Weight of r_goal in next.reward."),
    w_fov: float = typer.Option(0.02, help="Weight of r_FoV in next.reward."),
    w_terrain: float = typer.Option(0.5, help="Weight of r_terrain = -T in next.reward."),
    arrive_radius: float = typer.Option(0.5, help="Distance to the goal (m) that counts as arrived."),
    inference: Inference | None = typer.Option(None, help="How MC dropout is computed (default: the estimator file's)."),
    passes: int | None = typer.Option(None, help="MC-dropout passes n (default: the estimator file's)."),
    seed: int | None = typer.Option(None, help="Seed of the dropout masks (default: the estimator file's)."),
    as_json: bool = typer.Option(False, "--json", help=JSON_HELP),
) -> None:
    """Write DATASET relabelled with traversability.* features, reward terms, next.reward and next.done."""
    # lazy: numpy, LeRobot's reader and the estimators load only when this command runs, so `travdata --help` stays fast
    from travdata.label.estimator_file import load_estimator
    from travdata.label.relabel import RelabelSettings, relabel_dataset
    from travdata.label.rewards import RewardWeights

    weights = RewardWeights(goal=w_goal, fov=w_fov, terrain=w_terrain, arrive_radius_m=arrive_radius)
    mode = None if inference is None else Inference(inference).value
    settings = RelabelSettings(weights=weights, inference=mode, passes=passes, seed=seed)
    with quiet_lerobot():  # before the estimator loads: torch imports tqdm, which reads TQDM_DISABLE once
        loaded = load_estimator(estimator)
        # relabel_dataset applies the same rule once its progress has begun; here a refusal is the only line
        check_output_dir(out, [dataset, loaded.path], overwrite)
        with phase(progress_console(as_json), f"relabelling {dataset} with {loaded.path.name}"):
            report = relabel_dataset(dataset, out, loaded, settings, overwrite=overwrite)
    summary = report.record["summary"]
    method = report.record["estimator"]["settings"]["method"]
    if as_json:
        print_json({
            "out": report.out, "frames": report.frames, "episodes": report.episodes, "seconds": report.seconds,
            "estimator": {"path": loaded.path, "sha256": loaded.sha256, "settings": report.record["estimator"]["settings"]},
            "reward_weights": report.record["reward_weights"], "features_added": report.record["features_added"],
            "summary": summary,
        })
        return
    typer.echo(
        f"wrote {report.out}: {report.frames} frames, {report.episodes} episodes in {report.seconds:.1f} s; "
        f"estimator {loaded.path.name} ({method}, sha256 {loaded.sha256[:12]}); mean T {summary['mean_cost']:.3f}, "
        f"mean w1 {summary['mean_weight']:.2f}"
    )


@app.command("plot")
def plot_cmd(
    dataset: Path = typer.Argument(..., help="A dataset written by `travdata relabel rewards`."),
    out: Path | None = typer.Option(
        None, "--out", "-o", help=f"Folder for {' and '.join(PLOT_FILES)} (default: DATASET_plots beside the "
        "dataset); never inside the dataset."
    ),
    episode: int | None = typer.Option(None, help="Plot one episode only (default: all)."),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace the PNGs in --out if they exist."),
) -> None:
    """Draw T over time with its sigma band, and a top-down map of positions coloured by T (PNG)."""
    # lazy: numpy and LeRobot's reader (matplotlib later) load only when this command runs, so `travdata --help` stays fast
    from travdata.label.plot import plot_relabelled

    if out is None:
        out = dataset.parent / f"{dataset.name}_plots"
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out} is a file; give a folder for the PNGs")
    for name in PLOT_FILES:
        check_output_file(out / name, [dataset], overwrite, what="--out")
    for path in plot_relabelled(dataset, out, episode):
        typer.echo(f"wrote {path}")
