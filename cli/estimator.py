"""`travdata estimator ...`: fit, import and inspect traversability estimators."""

from __future__ import annotations

import typer

app = typer.Typer(
    help="Fit the traversability estimator (V_flat, V_terrain with MC dropout) or import a critic from elsewhere.",
    no_args_is_help=True,
)
