"""`travdata sim ...`: the MuJoCo quadruped, its scenes, recording ROS logs, fitting the critic.

Summaries and progress go to stdout; with --json stdout holds one JSON document and progress moves to
stderr (cli/output.py).
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from enum import StrEnum
from pathlib import Path
from typing import Annotated

import typer
from rich.console import Console
from rich.table import Table
from travdata.cli.line_progress import make_progress, phase
from travdata.cli.output import JSON_HELP, OVERWRITE_HELP, jsonable, print_json, progress_console

from travdata import __version__
from travdata.errors import ConfigError
from travdata.io.output_dir import check_output_file, check_output_log
from travdata.io.provenance import current_provenance

app = typer.Typer(
    help="Simulate the Go1-sized quadruped in MuJoCo: record ROS logs, view scenes, fit the locomotion critic.",
    no_args_is_help=True,
)


# Values of travdata.sim.scene.SCENE_NAMES, demonstrators.DEMONSTRATORS, record.RECORD_FORMATS and
# camera.BACKENDS, written out so `travdata --help` does not import MuJoCo; tests/cli/test_cli_choices.py checks
# that they stay equal.
class Scene(StrEnum):
    """Scene presets."""

    TRAIN = "train"
    SPARSE = "sparse"
    DENSE = "dense"
    UNSEEN = "unseen"


class Demonstrator(StrEnum):
    """Who drives the robot in a recording."""

    HUMAN = "human"
    HUMAN_CARELESS = "human-careless"
    GREEDY = "greedy"


class RecordFormat(StrEnum):
    """Log formats `sim record` writes."""

    MCAP = "mcap"
    ROSBAG2 = "rosbag2"
    ROS1 = "ros1"


class CameraBackend(StrEnum):
    """How the simulated camera renders."""

    RAY = "ray"
    GL = "gl"


# --- LOCO: locomotion controller tracking report and critic fitting ---------------------------------------


@app.command("track")
def track(
    friction: Annotated[
        list[float] | None,
        typer.Option("--friction", help="Ground friction(s) to test; repeat the option. Default: 1.0 (grass), 0.1 and 0.05 (the pools' range)."),
    ] = None,
    seconds: float = typer.Option(4.0, "--seconds", help="Seconds each command is held (the first 1 s is ignored)."),
    walk_seconds: float = typer.Option(
        15.0, "--walk-seconds", help="Seconds of each planner-like random-walk trial (0 skips them)."
    ),
    per_command: bool = typer.Option(False, "--per-command", help="Also print one row per command."),
    out: Annotated[
        Path | None, typer.Option("--out", "-o", help="Also write the full report (every trial) to this JSON file.")
    ] = None,
    overwrite: bool = typer.Option(False, "--overwrite", help=OVERWRITE_HELP),
    as_json: bool = typer.Option(False, "--json", help="Print the full report as JSON on stdout instead of tables."),
) -> None:
    """Measure the trot controller's velocity tracking over the command range on flat and slippery ground."""
    # lazy: MuJoCo and the controller (~0.5 s) and rich's progress bars load only when this command runs
    from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn

    from travdata.sim.tracking import DEFAULT_COMMANDS, random_walk_report, tracking_report

    if out is not None:
        check_output_file(out, [], overwrite, what="--out")
    frictions = friction or [1.0, 0.1, 0.05]
    report: dict = {}
    walks: dict = {}
    # The library reports no progress within a report: one step per friction and kind of trial.
    columns = (TextColumn("{task.description}", markup=False), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with make_progress(progress_console(as_json), columns) as bars:
        task = bars.add_task("tracking trials (per friction: held commands, random walks)",
                             total=len(frictions) * (2 if walk_seconds > 0 else 1))
        for mu in frictions:
            report.update(tracking_report(DEFAULT_COMMANDS, [mu], seconds=seconds))
            bars.advance(task)
            if walk_seconds > 0:
                walks.update(random_walk_report([mu], seconds=walk_seconds))
                bars.advance(task)
    payload = {
        str(mu): {"summary": s.to_dict(), "results": [r.to_dict() for r in rs]} for mu, (s, rs) in report.items()
    }
    for mu, (summary, results) in walks.items():
        payload[str(mu)]["random_walk"] = {"summary": summary.to_dict(), "results": [r.to_dict() for r in results]}
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(json.dumps(jsonable(payload), indent=2, allow_nan=False) + "\n")
    if as_json:
        print_json(payload)
        return
    table = Table(
        title=f"trot tracking: {len(DEFAULT_COMMANDS)} held commands x {seconds:g} s from standing"
        + (f"; 3 planner-like random walks x {walk_seconds:g} s" if walks else "")
    )
    table.caption = "lin RMSE, worst, slip: m/s; yaw RMSE, shake (roll/pitch rate): rad/s"
    for col in ("trial", "friction", "lin RMSE", "worst", "yaw RMSE", "shake", "slip", "falls"):
        table.add_column(col, justify="right")
    rows = [("held", mu, summary) for mu, (summary, _) in report.items()]
    rows += [("walk", mu, summary) for mu, (summary, _) in walks.items()]
    for kind, mu, summary in rows:
        table.add_row(
            kind,
            f"{mu:g}",
            f"{summary.lin_rmse_m_s:.3f}",
            f"{summary.worst_lin_rmse_m_s:.3f}",
            f"{summary.yaw_rmse_rad_s:.3f}",
            f"{summary.shake_rad_s:.3f}",
            f"{summary.slip_m_s:.3f}",
            str(summary.falls),
        )
    console = Console()
    console.print(table)
    if per_command:
        detail = Table(title="per held command")
        for col in ("friction", "vx", "vy", "yaw", "lin RMSE", "yaw RMSE", "shake", "fell"):
            detail.add_column(col, justify="right")
        for mu, (_, results) in report.items():
            for r in results:
                detail.add_row(
                    f"{mu:g}",
                    *(f"{c:+.2f}" for c in r.command),
                    f"{r.lin_rmse_m_s:.3f}",
                    f"{r.yaw_rmse_rad_s:.3f}",
                    f"{r.shake_rad_s:.3f}",
                    "yes" if r.fell else "no",
                )
        console.print(detail)
    if out is not None:
        typer.echo(f"wrote {out}")


@app.command("fit-critic")
def fit_critic_cmd(
    out: Annotated[
        Path, typer.Option("--out", "-o", help="Where to write the critic (.safetensors; its recipe goes beside, .json).")
    ] = Path("critic.safetensors"),
    episodes: int = typer.Option(400, "--episodes", help="Rollout episodes (random commands and frictions)."),
    episode_s: float = typer.Option(10.0, "--episode-seconds", help="Simulated seconds per episode."),
    epochs: int = typer.Option(30, "--epochs", help="Regression epochs per TD(lambda) round."),
    seed: int = typer.Option(0, "--seed", help="Seeds rollouts, initialisation and the validation split."),
    overwrite: bool = typer.Option(False, "--overwrite", help=OVERWRITE_HELP),
    as_json: bool = typer.Option(False, "--json", help=JSON_HELP),
) -> None:
    """Fit the trot controller's critic V^c by TD(lambda) policy evaluation and save it with its recipe.

    The defaults reproduce the shipped travdata/sim/assets/critic.safetensors:
    `travdata sim fit-critic --out travdata/sim/assets/critic.safetensors --overwrite`.
    """
    # lazy: torch and MuJoCo (seconds) load only when this command runs, so `travdata --help` stays fast
    import torch

    from travdata.sim.critic import CriticFitConfig, fit_critic, save_critic
    from travdata.sim.rollout import collect_locomotion_rollouts

    check_output_file(out, [], overwrite)
    check_output_file(out.with_suffix(".json"), [], overwrite, what="recipe file")
    torch.set_num_threads(int(os.environ.get("OMP_NUM_THREADS", "1")))
    base = CriticFitConfig()
    config = dataclasses.replace(
        base,
        rollout=dataclasses.replace(base.rollout, n_episodes=episodes, episode_s=episode_s, seed=seed),
        epochs=epochs,
        seed=seed,
    )
    start = time.perf_counter()
    # The library reports no progress of its own: two phases, rollouts then the TD(lambda) fit (the same
    # rollouts fit_critic would collect: they draw on numpy's generators only, not torch's).
    console = progress_console(as_json)
    with phase(console, f"rollouts: {episodes} episodes x {episode_s:g} s"):
        rollouts = collect_locomotion_rollouts(config.rollout)
    with phase(console, f"TD(lambda) fit: {config.td_rounds} rounds x {epochs} epochs"):
        model, report = fit_critic(config, rollouts)
    commit = current_provenance().git_commit or ""
    recipe = {
        "command": (
            f"travdata sim fit-critic --episodes {episodes} --episode-seconds {episode_s:g} "
            f"--epochs {epochs} --seed {seed}"
        ),
        "fit_config": config.to_dict(),
        "fit_report": report.to_dict(),
        "travdata_version": __version__,
        "git_commit": commit,
        "fit_seconds": round(time.perf_counter() - start, 1),
    }
    save_critic(out, model, recipe)
    if as_json:
        print_json({"out": out, "recipe_file": out.with_suffix(".json"), "size_bytes": out.stat().st_size,
                    "fit_seconds": recipe["fit_seconds"], "fit_report": report.to_dict()})
        return
    typer.echo(
        f"wrote {out} ({out.stat().st_size / 1024:.0f} KiB) and {out.with_suffix('.json')}: "
        f"held-out RMSE {report.val_rmse:.3f} (return std {report.target_std:.3f}), explained variance "
        f"{report.val_explained_variance:.3f}, mean V nominal "
        f"{report.val_mean_value_nominal:.3f} vs slippery "
        f"{report.val_mean_value_slippery:.3f}"
    )


# --- WORLD: recording ROS logs and viewing scenes ---------------------------------------------------------


@app.command("record")
def record_cmd(
    out: Annotated[Path, typer.Option("--out", "-o", help="Log to write: .mcap file, rosbag2 folder or .bag file.")],
    scene: Scene = typer.Option(Scene.TRAIN, "--scene", help="Scene preset."),
    demonstrator: Demonstrator = typer.Option(Demonstrator.HUMAN, "--demonstrator", help="Who drives."),
    seconds: float = typer.Option(30.0, "--seconds", help="Simulated seconds (ends early once all goals are met)."),
    fmt: RecordFormat = typer.Option(
        RecordFormat.MCAP, "--format", help="mcap (ROS2, default), rosbag2 (sqlite3 folder) or ros1 (.bag)."
    ),
    scene_seed: int | None = typer.Option(None, "--scene-seed", help="Layout seed (default: the preset's)."),
    goal_index: int = typer.Option(0, "--goal-index", help="Which entry of the fixed goal-seed list to use."),
    seed: int = typer.Option(0, "--seed", help="Seeds the demonstrator's noise."),
    width: int = typer.Option(64, "--width", help="Camera image width in pixels."),
    height: int = typer.Option(48, "--height", help="Camera image height in pixels."),
    backend: CameraBackend = typer.Option(
        CameraBackend.RAY, "--camera-backend", help="ray (GL-free, fast) or gl (MuJoCo Renderer)."
    ),
    spec_file: Annotated[
        Path | None, typer.Option("--spec", help="A scene spec JSON (schemas/scene.schema.json) instead of --scene.")
    ] = None,
    overwrite: bool = typer.Option(
        False, "--overwrite", help="Replace --out (and its .scene.json) if it exists; only a log is ever replaced."
    ),
    as_json: bool = typer.Option(False, "--json", help=JSON_HELP),
) -> None:
    """Drive a demonstrator through a scene and write the go1-preset topics as a ROS log."""
    # lazy: MuJoCo and the simulator (~1 s) load only when this command runs, so `travdata --help` stays fast
    from travdata.sim.camera import CameraConfig
    from travdata.sim.record import record, sidecar_path
    from travdata.sim.scene import generate_scene, load_scene_spec

    fmt, scene, demo = RecordFormat(fmt).value, Scene(scene).value, Demonstrator(demonstrator).value
    inputs = [spec_file] if spec_file is not None else []
    check_output_log(out, inputs, overwrite, folder=fmt == "rosbag2")  # record() checks the rest (suffix, format)
    check_output_file(sidecar_path(out), inputs, overwrite, what="scene file")
    spec = load_scene_spec(spec_file) if spec_file else generate_scene(scene, scene_seed, goal_index)
    # record() reports no progress of its own: a spinner with the elapsed time
    with phase(progress_console(as_json), f"recording {seconds:g} s of {spec.name} with {demo}"):
        summary = record(
            out,
            scene=spec,
            demonstrator=demo,
            seconds=seconds,
            fmt=fmt,
            seed=seed,
            camera=CameraConfig(width=width, height=height, backend=CameraBackend(backend).value),
            overwrite=overwrite,
        )
    if as_json:
        print_json(record_json(summary, len(spec.goals)))
        return
    total = sum(summary.messages.values())
    typer.echo(
        f"wrote {summary.path} ({fmt}): {summary.seconds:.1f} s simulated, {total} messages on "
        f"{len(summary.messages)} topics; goals reached {summary.goals_reached}/{len(spec.goals)}, "
        f"collisions {summary.collision_count}, pool time {summary.pool_time_s:.1f} s, "
        f"path {summary.path_length_m:.1f} m{', robot fell' if summary.fallen else ''}"
    )


def record_json(summary, goals: int) -> dict:
    """A RecordSummary as `--json` prints it: every field but the 50 Hz trajectory, plus the scene's goal count."""
    from travdata.sim.record import sidecar_path  # lazy, as in record_cmd: the module loads MuJoCo

    return {
        "path": summary.path, "scene_file": sidecar_path(summary.path), "format": summary.fmt, "scene": summary.scene,
        "demonstrator": summary.demonstrator, "seconds": summary.seconds, "messages": summary.messages,
        "goals": goals, "goals_reached": summary.goals_reached, "collision_count": summary.collision_count,
        "pool_time_s": summary.pool_time_s, "path_length_m": summary.path_length_m, "fallen": summary.fallen,
    }


@app.command("view")
def view_cmd(
    out: Annotated[Path, typer.Option("--out", "-o", help="PNG to write.")] = Path("scene.png"),
    scene: Scene = typer.Option(Scene.TRAIN, "--scene", help="Scene preset (ignored with --log, which names its scene)."),
    scene_seed: int | None = typer.Option(None, "--scene-seed", help="Layout seed (default: the preset's)."),
    goal_index: int = typer.Option(0, "--goal-index", help="Which entry of the fixed goal-seed list to use."),
    log: Annotated[
        Path | None, typer.Option("--log", help="A recorded log: draw its /odom trajectory in its own scene.")
    ] = None,
    spec_file: Annotated[
        Path | None, typer.Option("--spec", help="A scene spec JSON (schemas/scene.schema.json) instead of --scene.")
    ] = None,
    write_spec: Annotated[
        Path | None, typer.Option("--write-spec", help="Also save the scene's spec as JSON (to edit and --spec).")
    ] = None,
    overwrite: bool = typer.Option(False, "--overwrite", help=OVERWRITE_HELP),
) -> None:
    """Write a top-down PNG of a scene with pools, obstacles, goals and optionally a recorded trajectory."""
    # lazy: MuJoCo and the simulator (~1 s) load only when this command runs, so `travdata --help` stays fast
    from travdata.sim.record import read_scene_info
    from travdata.sim.scene import SceneSpec, generate_scene, load_scene_spec
    from travdata.sim.view import render_topdown, trajectory_from_log

    inputs = [p for p in (log, spec_file) if p is not None]
    if log is not None and log.with_name(log.name + ".scene.json").exists():
        inputs.append(log.with_name(log.name + ".scene.json"))
    check_output_file(out, inputs, overwrite)
    if write_spec is not None:
        check_output_file(write_spec, inputs, overwrite, what="--write-spec")
        if write_spec.resolve() == out.resolve():
            raise ConfigError(f"--write-spec {write_spec} is the same file as --out; give them different names")
    trajectory = None
    if log is not None:
        # the scene travels inside MCAP and rosbag2 logs; ROS1 bags (and older logs) keep it in <log>.scene.json
        spec = SceneSpec.from_dict(read_scene_info(log)["scene"], where=str(log))
        trajectory = trajectory_from_log(log)
    elif spec_file is not None:
        spec = load_scene_spec(spec_file)
    else:
        spec = generate_scene(Scene(scene).value, scene_seed, goal_index)
    render_topdown(spec, out, trajectory)
    if write_spec is not None:
        write_spec.write_text(json.dumps(spec.to_dict(), indent=1) + "\n")
    typer.echo(f"wrote {out}" + (f" and {write_spec}" if write_spec else ""))


# --- UNCERTAINTY: the paper's sigma under a large disturbance ---------------------------------------------


@app.command("disturbance")
def disturbance_cmd(
    out: Annotated[
        Path, typer.Option("--out", "-o", help="PNG to write (sigma over time, both runs); the JSON goes beside it.")
    ] = Path("sigma.png"),
    estimator: str = typer.Option("builtin", "--estimator", help="A value estimator file, or builtin."),
    push_speed: float = typer.Option(1.5, "--push-speed", help="Planar velocity kick of the push, m/s (0: none)."),
    push_direction: float = typer.Option(
        90.0, "--push-direction", help="Push direction in the body frame, degrees (0 forward, 90 to the left)."
    ),
    friction_drop: float | None = typer.Option(
        None, "--friction-drop", help="Also (or instead) drop the ground friction to this value at the disturbance."
    ),
    friction_drop_s: float = typer.Option(1.0, "--friction-drop-seconds", help="How long the friction drop lasts."),
    friction: float = typer.Option(0.8, "--friction", help="Ground friction otherwise (grass-like)."),
    vx: float = typer.Option(0.5, "--vx", help="Forward command held throughout, m/s."),
    seconds: float = typer.Option(10.0, "--seconds", help="Simulated seconds of each run."),
    at: float = typer.Option(5.0, "--at", help="Time of the disturbance, s."),
    window: float = typer.Option(2.0, "--window", help="Seconds after the disturbance in which the peak is read."),
    rate_hz: float = typer.Option(50.0, "--rate-hz", help="Rate sigma is read at (50: every control step; 5: the planner's)."),
    inference: str | None = typer.Option(None, "--inference", help="MC-dropout mode (default: the file's)."),
    passes: int | None = typer.Option(None, "--passes", help="Dropout passes n (default: the file's)."),
    seed: int = typer.Option(0, "--seed", help="Seeds the start heading, gait phase and dropout masks."),
    overwrite: bool = typer.Option(False, "--overwrite", help=OVERWRITE_HELP),
    as_json: bool = typer.Option(False, "--json", help=JSON_HELP),
) -> None:
    """Push the walking robot hard once and plot sigma beside nominal walking (the paper's Sec. VI figure)."""
    # lazy: MuJoCo and the estimator (~1 s) load only when this command runs, so `travdata --help` stays fast
    from travdata.eval.uncertainty import DisturbanceConfig, disturbance_experiment, json_path
    from travdata.label.estimator_file import BUILTIN, resolve_estimator_path

    if out.suffix.lower() != ".png":
        raise ConfigError(f"--out {out} must name a .png file (the JSON is written beside it, as .json)")
    config = DisturbanceConfig(
        seconds=seconds, disturb_at_s=at, push_speed_m_s=push_speed, push_direction_deg=push_direction,
        friction_drop=friction_drop, friction_drop_s=friction_drop_s, friction=friction, command=(vx, 0.0, 0.0),
        window_s=window, rate_hz=rate_hz, inference=inference, passes=passes, seed=seed,
    )
    source = resolve_estimator_path(estimator)
    inputs = [] if estimator == BUILTIN or estimator.startswith(f"{BUILTIN}:") else [source]
    check_output_file(out, inputs, overwrite)
    check_output_file(json_path(out), inputs, overwrite, what="JSON file")
    with phase(progress_console(as_json), f"nominal and disturbed runs of {seconds:g} s"):
        result = disturbance_experiment(config, estimator, out)
    summary = {
        "png": out, "json": json_path(out), "rise_ratio": result.rise_ratio,
        "nominal_rise_ratio": result.nominal_rise_ratio, "mean_ratio": result.mean_ratio,
        "nominal_mean_ratio": result.nominal_mean_ratio, "disturbed_fell_at_s": result.disturbed.fell_at_s,
        "nominal_fell_at_s": result.nominal.fell_at_s,
    }
    if as_json:
        print_json(summary)
        return
    fell = result.disturbed.fell_at_s
    typer.echo(
        f"wrote {out} and {json_path(out)}: sigma peak in the {window:g} s after the disturbance / mean before = "
        f"{result.rise_ratio:.2f} (nominal run {result.nominal_rise_ratio:.2f}); window mean / mean before = "
        f"{result.mean_ratio:.2f} (nominal {result.nominal_mean_ratio:.2f})"
        + (f"; the disturbed robot fell at {fell:.2f} s" if fell is not None else "")
    )
