"""`travdata quickstart`: the main job end to end on an embedded default, with no user data."""

from __future__ import annotations

import math
from pathlib import Path

import typer
from rich.console import Console

from travdata.errors import ConfigError

console = Console(markup=False, emoji=False, highlight=False)  # paths are the user's; print them as given


def quickstart(
    out: Path = typer.Option(Path("runs/quickstart"), "--out", help="Folder for the log, dataset and pictures."),
    seconds: float = typer.Option(20.0, help="Simulated seconds to record."),
    overwrite: bool = typer.Option(True, help="Replace the dataset of an earlier quickstart."),
) -> None:
    """Record a simulated Go1 run as a ROS2 MCAP log, convert it to a LeRobot dataset and print the summary.

    The log goes through exactly the path a real robot's log takes (`travdata convert logs`), so this is the
    quickest way to see what the converter does. Files: OUT/train_human.mcap, OUT/dataset/, OUT/scene.png.
    """
    from travdata.cli.convert import convert_logs_command

    from travdata.sim.camera import CameraConfig
    from travdata.sim.record import record
    from travdata.sim.scene import generate_scene
    from travdata.sim.view import render_topdown, trajectory_from_log

    if not (math.isfinite(seconds) and seconds > 0):
        raise ConfigError(f"--seconds must be a finite number of seconds > 0, not {seconds:g}")
    out.mkdir(parents=True, exist_ok=True)
    log = out / "train_human.mcap"
    spec = generate_scene("train", None, 0)
    console.rule("1/3 record a simulated run (training scene, human teleop stand-in)")
    camera = CameraConfig(width=64, height=48)
    summary = record(log, scene=spec, demonstrator="human", seconds=seconds, fmt="mcap", seed=0, camera=camera,
                     overwrite=overwrite)
    console.print(f"wrote {summary.path}: {summary.seconds:.1f} s, goals reached {summary.goals_reached}, "
                  f"pool time {summary.pool_time_s:.1f} s, collisions {summary.collision_count}")
    console.rule("2/3 convert it to a LeRobot v3.0 dataset")
    # The depth video's range is the simulated camera's (10 m), so no depth is clipped.
    convert_logs_command(
        logs=[log], out=out / "dataset", preset="go1", mapping=None, fps=5.0, workers=1, executor="inline",
        ray_address=None, depth_format="video", depth_max_m=camera.max_depth_m, time_source=None, skip_bad=False,
        overwrite=overwrite,
    )
    console.rule("3/3 draw the run over the scene")
    render_topdown(spec, out / "scene.png", trajectory_from_log(log))
    console.print(f"wrote {out / 'scene.png'}\n"
                  f"load it: LeRobotDataset('local/dataset', root='{out / 'dataset'}', depth_output_unit='m')")
