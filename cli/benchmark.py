"""`travdata benchmark ...`: train and score the planners of the paper's studies in MuJoCo."""

from __future__ import annotations

import typer

app = typer.Typer(
    help="Train RLPD, SAC, SAC+BC and BC on the same data in MuJoCo scenes and report the paper's metrics.",
    no_args_is_help=True,
)
