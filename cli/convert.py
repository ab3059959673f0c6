"""`travdata convert ...`: robot logs into LeRobot datasets."""

from __future__ import annotations

import typer

app = typer.Typer(help="Convert ROS1/ROS2/MCAP robot logs into LeRobot v3.0 datasets.", no_args_is_help=True)
