"""`travdata estimator ...`: fit, import and inspect traversability estimators.

Outputs follow travdata's file rule (`check_output_file`, before any work): an existing file is replaced only
with --overwrite, never a folder or an input; missing parent folders are created, as every travdata writer
does. Everything is printed with typer.echo (plain text, no rich markup), so `x[red].safetensors` prints as named;
`--json` prints one JSON document on stdout and moves progress to stderr (cli/output.py).
"""

from __future__ import annotations

import dataclasses
import json
from enum import StrEnum
from pathlib import Path

import typer
from travdata.cli.line_progress import phase
from travdata.cli.output import JSON_HELP, print_json, progress_console

from travdata.io.output_dir import check_output_file

app = typer.Typer(
    help="Fit the traversability estimator (V_flat, V_terrain with MC dropout) or import a critic from elsewhere.",
    no_args_is_help=True,
)


# Values of travdata.label.estimator_file.METHODS and travdata.label.network.ACTIVATIONS, written out so
# `travdata --help` does not import torch; tests/cli/test_cli_choices.py checks that they stay equal.
class Method(StrEnum):
    """What an estimator file computes T from."""

    VALUE = "value"
    TRACKING = "tracking"
    SYSID = "sysid"


class Activation(StrEnum):
    """Hidden activations a critic may use."""

    ELU = "elu"
    RELU = "relu"
    TANH = "tanh"
    LEAKY_RELU = "leaky_relu"
    SELU = "selu"
    SILU = "silu"
    IDENTITY = "identity"


@app.command("inspect")
def inspect_cmd(
    estimator: str = typer.Argument(..., help="Estimator file, or 'builtin'."),
    as_json: bool = typer.Option(False, "--json", help=JSON_HELP),
) -> None:
    """Print an estimator file's header (settings, network shapes, provenance) and its sha256."""
    # lazy: numpy and the estimator code (~0.2 s) load only when this command runs, so `travdata --help` stays fast
    from travdata.label.estimator_file import load_estimator

    loaded = load_estimator(estimator)
    if as_json:
        print_json({"path": loaded.path, "sha256": loaded.sha256, "header": loaded.estimator.header()})
        return
    typer.echo(f"{loaded.path}\nsha256 {loaded.sha256}")
    typer.echo(json.dumps(loaded.estimator.header(), indent=2, sort_keys=True))


@app.command("import")
def import_cmd(
    critic: Path = typer.Argument(
        ..., help="rsl_rl / legged_gym / Isaac Lab .pt, TorchScript, or .safetensors critic."
    ),
    out: Path = typer.Option(
        ..., "--out", "-o", help="Estimator file to write (.safetensors); missing parent folders are created."
    ),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace --out if it exists (a file, never an input)."),
    flat_from: str = typer.Option(
        ...,
        "--flat-from",
        help="Where V_flat and the gains come from: an estimator file (or 'builtin') whose V_flat, spec, gains and "
        "T_track to reuse; with --input-spec, 'nominal' (V_flat = the critic at the nominal flat-ground "
        "observation, b rescaled to the critic's value scale) or a file made for the same input spec.",
    ),
    input_spec: str | None = typer.Option(
        None,
        "--input-spec",
        help="The critic's input spec: a YAML/JSON file (schemas/critic_input_spec.schema.json) or a preset "
        "name (legged_gym-go1). Recorded in the estimator file, so relabel builds the same inputs.",
    ),
    gain_b: float | None = typer.Option(
        None, "--gain-b", help="Set the gain b of w1 = clip(a - b sigma, 0, 1) instead of the derived one."
    ),
    dropout: float = typer.Option(0.1, help="Dropout rate inserted before the critic's output layer."),
    activation: Activation | None = typer.Option(
        None, help="Hidden activation of the critic (default: the file's own, else elu)."
    ),
    cost_window_s: float | None = typer.Option(
        None,
        "--cost-window-s",
        help="Average T over this many seconds of past frames; set it to your robot's gait period so a one-frame "
        "critic's gait-phase error averages out (default: --flat-from's window; builtin's is the simulated "
        "trot's 0.4 s; 0: per frame).",
    ),
    as_json: bool = typer.Option(False, "--json", help=JSON_HELP),
) -> None:
    """Wrap a critic trained elsewhere as V_terrain (no fine-tuning) next to a V_flat on its value scale.

    A legged_gym / Isaac Lab critic reads its own observation: pass --input-spec (e.g. the legged_gym-go1
    preset) and --flat-from nominal. The builtin V_flat and gains belong to the builtin critic's value scale and
    are refused for a critic with its own input spec. To fine-tune on simulated returns as Algorithm 1 does, use
    `travdata estimator fit --critic FILE`.
    """
    # lazy: torch (~2 s) loads only when this command runs, so `travdata --help` stays fast
    from travdata.label.critic_import import FLAT_NOMINAL, import_critic
    from travdata.label.critic_spec import load_critic_spec
    from travdata.label.estimator_file import resolve_estimator_path

    inputs = [critic] if flat_from == FLAT_NOMINAL else [critic, resolve_estimator_path(flat_from)]
    if input_spec is not None and Path(input_spec).is_file():
        inputs.append(Path(input_spec))
    check_output_file(out, inputs=inputs, overwrite=overwrite, what="--out")
    spec = load_critic_spec(input_spec) if input_spec is not None else None
    imported = import_critic(
        critic,
        flat_from,
        input_spec=spec,
        dropout=dropout,
        activation=None if activation is None else Activation(activation).value,
        gain_b=gain_b,
    )
    made, net = imported.estimator, imported.estimator.v_terrain
    if cost_window_s is not None:
        made = dataclasses.replace(made, cost_window_s=cost_window_s)  # EstimatorFile checks the range
    sha = made.save(out)
    if as_json:
        print_json({"out": out, "sha256": sha, "critic": critic, "critic_sha256": imported.notes["critic_sha256"],
                    "flat_from": flat_from, "input_spec": spec.source if spec else None,
                    "gains": {"a": made.gains.a, "b": made.gains.b},
                    "v_terrain": {"input_size": net.input_size, "hidden_sizes": net.hidden_sizes,
                                  "dropout": net.dropout_p}})
        return
    typer.echo(f"wrote {out} (sha256 {sha[:12]}): V_terrain {net.input_size}-{'-'.join(map(str, net.hidden_sizes))}-1"
               f", gains a={made.gains.a:.4g} b={made.gains.b:.4g}" + (f", input spec {spec.source}" if spec else ""))


@app.command("fit")
def fit_cmd(
    out: Path = typer.Option(
        ..., "--out", "-o", help="Estimator file to write (.safetensors); missing parent folders are created."
    ),
    overwrite: bool = typer.Option(False, "--overwrite", help="Replace --out and --report if they exist."),
    critic: str = typer.Option(
        "builtin", help="Critic V^c to start from: 'builtin' (the simulator's), 'fit' (fit a small one now) or a file."
    ),
    input_spec: str | None = typer.Option(
        None,
        "--input-spec",
        help="The --critic file's input spec: a YAML/JSON file (schemas/critic_input_spec.schema.json) or a preset "
        "name (legged_gym-go1), built from the simulator's columns; recorded in the estimator file.",
    ),
    method: Method = typer.Option(Method.VALUE, help="value (the paper), sysid or tracking (the baselines)."),
    episodes: int = typer.Option(
        200,
        help="Rollout episodes per data set (flat, terrain). The shipped fit: 200 reached held-out R^2 0.86 (V_flat) "
        "and 0.60 (V_terrain) in 14 min on one core; 72 (6 min) gave 0.84 and 0.61 and a noisier T, 24 gave 0.37 "
        "and 0.50 (with the critic before a2fbec5).",
    ),
    episode_s: float = typer.Option(8.0, help="Simulated seconds per episode."),
    dropout: float = typer.Option(0.1, help="Dropout rate before V_terrain's output layer."),
    epochs: int = typer.Option(30, help="Training epochs for V_flat and V_terrain."),
    passes: int = typer.Option(20, help="MC-dropout passes n stored in the file."),
    seed: int = typer.Option(0, help="Seed of rollouts and training."),
    calibrate_flat: bool = typer.Option(
        True,
        "--calibrate-flat/--no-calibrate-flat",
        help="Shift V_flat by one constant so that T_value averages zero on fresh flat-ground walks (V_terrain "
        "reads firm ground below its return); --no-calibrate-flat keeps Algorithm 1's V_flat as fitted.",
    ),
    cost_window_s: float | None = typer.Option(
        None,
        "--cost-window-s",
        help="T is the mean of the per-frame T over this many seconds of past frames, so a one-frame critic's "
        "gait-phase error averages out (default: one period of the simulated trot, 0.4 s; 0: per frame, as the "
        "paper writes T).",
    ),
    report: Path | None = typer.Option(None, help="Also write the fit report (R^2, sigma growth) as JSON here."),
    as_json: bool = typer.Option(False, "--json", help=JSON_HELP),
) -> None:
    """Algorithm 1: fit V_flat on flat-ground returns and V_terrain from V^c + dropout on complex terrain.

    A critic trained elsewhere (e.g. a legged_gym Go1 checkpoint) needs its input spec: --critic FILE
    --input-spec legged_gym-go1. V_terrain is then that critic fine-tuned on simulated returns, and V_flat and the
    gains are fitted for it. The simulator has no policy action: locomotion.last_action is approximated by its
    controller's last joint targets in legged_gym's units, (targets - default pose) / 0.25.
    """
    # lazy: torch and MuJoCo (seconds) load only when this command runs, so `travdata --help` stays fast
    from travdata.eval.estimator_fit import EstimatorFitConfig, fit_estimator

    inputs = [] if critic in ("builtin", "fit") else [Path(critic)]
    if input_spec is not None and Path(input_spec).is_file():
        inputs.append(Path(input_spec))
    check_output_file(out, inputs=inputs, overwrite=overwrite, what="--out")
    if report is not None:
        check_output_file(report, inputs=[*inputs, out], overwrite=overwrite, what="--report")
    method = Method(method).value
    cfg = EstimatorFitConfig(
        method=method,
        critic=critic,
        input_spec=input_spec,
        episodes=episodes,
        episode_s=episode_s,
        dropout=dropout,
        epochs=epochs,
        passes=passes,
        seed=seed,
        calibrate_flat=calibrate_flat,
        **({} if cost_window_s is None else {"cost_window_s": cost_window_s}),
    )
    # fit_estimator reports no progress of its own: a spinner with the elapsed time and what it simulates
    rollouts = "" if method == "tracking" else f": {episodes} episodes x {episode_s:g} s per rollout set"
    with phase(progress_console(as_json), f"fitting the {method} estimator{rollouts}"):
        result = fit_estimator(cfg, out)
    text = json.dumps(result.report, indent=2, sort_keys=True)
    if report is not None:
        report.parent.mkdir(parents=True, exist_ok=True)
        report.write_text(text)
    if as_json:
        print_json({"out": out, "sha256": result.sha256, "report_file": report, "report": result.report})
        return
    typer.echo(text)
    typer.echo(f"wrote {out} (sha256 {result.sha256[:12]})")
