"""`travdata relabel ...`: attach traversability and planner rewards to a LeRobot dataset."""

from __future__ import annotations

import typer

app = typer.Typer(
    help="Run the frozen critic-based traversability estimator over a dataset and write a relabelled copy.",
    no_args_is_help=True,
)
