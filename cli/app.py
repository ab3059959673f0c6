"""The root `travdata` Typer app: wires the command groups together and handles errors and --version."""

from __future__ import annotations

import typer
from travdata.cli import benchmark, convert, estimator, quickstart, relabel, sim
from travdata.cli.errors import run_guarded, set_debug

from travdata import __version__

app = typer.Typer(
    name="travdata",
    help=(
        "Traversability-aware legged navigation data toolkit.\n\n"
        "Typical flow: `travdata sim record` (or your robot's logs) -> `travdata convert logs` -> "
        "`travdata relabel rewards` -> `travdata benchmark methods`."
    ),
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)
app.add_typer(convert.app, name="convert")
app.add_typer(relabel.app, name="relabel")
app.add_typer(estimator.app, name="estimator")
app.add_typer(benchmark.app, name="benchmark")
app.add_typer(sim.app, name="sim")
app.command("quickstart")(quickstart.quickstart)


def _print_version(value: bool) -> None:
    if value:
        typer.echo(f"travdata {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", callback=_print_version, is_eager=True, help="Print the version and exit."
    ),
    debug: bool = typer.Option(
        False, "--debug", help="Show full tracebacks instead of one-line errors (goes before the subcommand)."
    ),
) -> None:
    set_debug(debug)


def main() -> None:
    """Console-script entry point: every command's errors go through `run_guarded` (one line, exit 2 or 1)."""
    run_guarded(app)


if __name__ == "__main__":
    main()
