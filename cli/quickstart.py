"""`travdata quickstart`: the main job end to end on an embedded default, with no user data."""

from __future__ import annotations

import math
from pathlib import Path

import typer
from rich.console import Console
from travdata.cli.convert import Executor, conversion_json, convert_to_dataset, print_summary
from travdata.cli.line_progress import phase
from travdata.cli.output import JSON_HELP, print_json, progress_console
from travdata.cli.sim import record_json

from travdata.errors import ConfigError
from travdata.io.output_dir import check_output_dir, check_output_file, check_output_log

console = Console(markup=False, emoji=False, highlight=False)  # paths are the user's; print them as given

LOG_NAME = "train_human.mcap"
DATASET_NAME = "dataset"
PICTURE_NAME = "scene.png"


def quickstart(
    out: Path = typer.Option(Path("runs/quickstart"), "--out", "-o", help="Folder for the log, dataset and picture."),
    seconds: float = typer.Option(20.0, help="Simulated seconds to record."),
    overwrite: bool = typer.Option(False, help="Replace the log, dataset and picture of an earlier quickstart in --out."),
    as_json: bool = typer.Option(False, "--json", help=JSON_HELP),
) -> None:
    """Record a simulated Go1 run as a ROS2 MCAP log, convert it to a LeRobot dataset and print the summary.

    The log goes through exactly the path a real robot's log takes (`travdata convert logs`), so this is the
    quickest way to see what the converter does. Files: OUT/train_human.mcap (and its .scene.json),
    OUT/dataset/, OUT/scene.png; an earlier run's are refused unless --overwrite.
    """
    # lazy: MuJoCo and the simulator (~1 s) load only when this command runs, so `travdata --help` stays fast
    from travdata.sim.camera import CameraConfig
    from travdata.sim.record import record, sidecar_path
    from travdata.sim.scene import generate_scene
    from travdata.sim.view import render_topdown, trajectory_from_log

    if not (math.isfinite(seconds) and seconds > 0):
        raise ConfigError(f"--seconds must be a finite number of seconds > 0, not {seconds:g}")
    log, dataset, picture = out / LOG_NAME, out / DATASET_NAME, out / PICTURE_NAME
    # Every output is checked before the simulation starts, so a refused one costs nothing.
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out} is a file; give a folder for the quickstart's files")
    check_output_log(log, [], overwrite, folder=False, what="quickstart log")
    check_output_file(sidecar_path(log), [], overwrite, what="quickstart scene file")
    check_output_dir(dataset, [log], overwrite, what="quickstart dataset")
    check_output_file(picture, [log, dataset], overwrite, what="quickstart picture")
    steps = progress_console(as_json)  # the step headings are progress: with --json stdout holds the JSON only
    out.mkdir(parents=True, exist_ok=True)
    spec = generate_scene("train", None, 0)
    steps.rule("1/3 record a simulated run (training scene, human teleop stand-in)")
    camera = CameraConfig(width=64, height=48)
    with phase(steps, f"recording {seconds:g} s"):
        summary = record(log, scene=spec, demonstrator="human", seconds=seconds, fmt="mcap", seed=0, camera=camera,
                         overwrite=overwrite)
    if not as_json:
        console.print(f"wrote {summary.path}: {summary.seconds:.1f} s, goals reached {summary.goals_reached}, "
                      f"pool time {summary.pool_time_s:.1f} s, collisions {summary.collision_count}")
    steps.rule("2/3 convert it to a LeRobot v3.0 dataset")
    # The depth video's range is the simulated camera's (10 m), so no depth is clipped.
    result = convert_to_dataset([log], dataset, executor=Executor.INLINE, depth_max_m=camera.max_depth_m,
                                overwrite=overwrite, progress_to=steps)
    if not as_json:
        print_summary(result)
    steps.rule("3/3 draw the run over the scene")
    render_topdown(spec, picture, trajectory_from_log(log))
    load = f"LeRobotDataset('local/{DATASET_NAME}', root='{dataset}', depth_output_unit='m')"
    if as_json:
        print_json({"log": record_json(summary, len(spec.goals)), "dataset": conversion_json(result),
                    "picture": picture, "load": load})
        return
    console.print(f"wrote {picture}\nload it: {load}")
