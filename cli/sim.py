"""`travdata sim ...`: the MuJoCo quadruped, its scenes, recording ROS logs, fitting the critic."""

from __future__ import annotations

import typer

app = typer.Typer(
    help="Simulate the Go1-sized quadruped in MuJoCo: record ROS logs, view scenes, fit the locomotion critic.",
    no_args_is_help=True,
)
