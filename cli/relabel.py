"""`travdata relabel ...`: attach traversability and planner rewards to a LeRobot dataset.

Everything is printed with typer.echo (plain text, never rich markup), so a user's `run[red]` prints as named.
"""

from __future__ import annotations

from pathlib import Path

import typer

app = typer.Typer(
    help="Run the frozen critic-based traversability estimator over a dataset and write a relabelled copy.",
    no_args_is_help=True,
)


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
    inference: str | None = typer.Option(
        None, help="naive | trunk_once | trunk_shared | closed_form (default: the estimator file's)."
    ),
    passes: int | None = typer.Option(None, help="MC-dropout passes n (default: the estimator file's)."),
    seed: int | None = typer.Option(None, help="Seed of the dropout masks (default: the estimator file's)."),
) -> None:
    """Write DATASET relabelled with traversability.* features, reward terms, next.reward and next.done."""
    from travdata.label.estimator_file import load_estimator
    from travdata.label.relabel import RelabelSettings, relabel_dataset
    from travdata.label.rewards import RewardWeights

    weights = RewardWeights(goal=w_goal, fov=w_fov, terrain=w_terrain, arrive_radius_m=arrive_radius)
    settings = RelabelSettings(weights=weights, inference=inference, passes=passes, seed=seed)
    loaded = load_estimator(estimator)
    report = relabel_dataset(dataset, out, loaded, settings, overwrite=overwrite)
    summary = report.record["summary"]
    typer.echo(
        f"wrote {report.out}: {report.frames} frames, {report.episodes} episodes in {report.seconds:.1f} s; "
        f"estimator {loaded.path.name} ({report.record['estimator']['settings']['method']}, "
        f"sha256 {loaded.sha256[:12]}); mean T {summary['mean_cost']:.3f}, mean w1 {summary['mean_weight']:.2f}"
    )


@app.command("plot")
def plot_cmd(
    dataset: Path = typer.Argument(..., help="A dataset written by `travdata relabel rewards`."),
    out: Path | None = typer.Option(None, "--out", "-o", help="Folder for the PNGs (default: DATASET_plots beside the dataset)."),
    episode: int | None = typer.Option(None, help="Plot one episode only (default: all)."),
) -> None:
    """Draw T over time with its sigma band, and a top-down map of positions coloured by T (PNG)."""
    from travdata.label.plot import plot_relabelled

    if out is None:
        out = dataset.parent / f"{dataset.name}_plots"
    for path in plot_relabelled(dataset, out, episode):
        typer.echo(f"wrote {path}")
