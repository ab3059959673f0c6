"""`travdata relabel rewards` and `travdata estimator ...` on bad input: one line, exit 2, nothing written or touched.

Datasets are converted here from a short sample log (the real converter) and damaged by hand; estimator files and
critic checkpoints are written by travdata's own writers and torch.save. Every case snapshots the input and the
output's folder before the run and compares after it. Relabelling never reaches the network: sockets are refused.
"""

from __future__ import annotations

import json
import shutil
import socket
from pathlib import Path

import numpy as np
import pytest
from bad_input_helpers import assert_one_line_error, assert_usage_error, run_cli, tree_state

from travdata.io.convert.convert_log import ConvertOptions
from travdata.io.convert.convert_many import convert_logs
from travdata.io.convert.mapping import load_mapping
from travdata.io.convert.sample_log import SampleLogSpec, write_sample_log
from travdata.io.logs.open_log import group_logs
from travdata.label.estimator_file import load_estimator

DATA = Path("data/chunk-000/file-000.parquet")
VIDEO = Path("videos/observation.images.depth/chunk-000/file-000.mp4")


@pytest.fixture(scope="module")
def converted(tmp_path_factory) -> Path:
    """A 2 s sample log converted with the go1 preset (colour and depth videos); tests copy it, never change it."""
    tmp = tmp_path_factory.mktemp("label_bad")
    log = write_sample_log(tmp / "log.mcap", "mcap", SampleLogSpec(duration_s=2.0))
    convert_logs(group_logs([log]), tmp / "ds", load_mapping(), ConvertOptions(fps=5.0), executor="inline")
    return tmp / "ds"


@pytest.fixture
def dataset(converted: Path, tmp_path: Path) -> Path:
    """A private copy of the converted dataset, to damage."""
    root = tmp_path / "in" / "ds"
    shutil.copytree(converted, root)
    return root


@pytest.fixture(autouse=True)
def no_network(monkeypatch: pytest.MonkeyPatch) -> None:
    """Any host lookup or connection fails the test (LeRobot would ask the Hugging Face Hub)."""

    def refuse(*args, **kwargs):
        raise AssertionError(f"network access attempted: {args[1:] or args}")

    monkeypatch.setattr(socket.socket, "connect", refuse)
    monkeypatch.setattr(socket, "getaddrinfo", refuse)


def _relabel(dataset: Path, out: Path, *extra: str, estimator: str = "builtin:tracking") -> list[str]:
    return ["relabel", "rewards", str(dataset), "--estimator", estimator, "--out", str(out), *extra]


def _truncate(path: Path) -> None:
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])


def _nan_velocity(root: Path) -> None:
    """Frame 3's observation.velocity becomes NaN (the parquet's schema and metadata kept)."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    table = pq.read_table(root / DATA)
    rows = table.column("observation.velocity").to_pylist()
    rows[3] = [float("nan"), *rows[3][1:]]
    index = table.column_names.index("observation.velocity")
    column = pa.array(rows, type=table.schema.field(index).type)
    pq.write_table(table.set_column(index, table.schema.field(index), column), root / DATA)


DAMAGE = {
    "no info.json": (lambda r: (r / "meta/info.json").unlink(), ["no meta/info.json"]),
    "info.json not JSON": (lambda r: (r / "meta/info.json").write_text("{"), ["meta/info.json cannot be read"]),
    "truncated data": (lambda r: _truncate(r / DATA), [str(DATA), "not a readable parquet file"]),
    "truncated episodes": (lambda r: _truncate(r / "meta/episodes/chunk-000/file-000.parquet"),
                           ["meta/episodes/chunk-000/file-000.parquet", "not a readable parquet file"]),
    "no video": (lambda r: (r / VIDEO).unlink(), [str(VIDEO), "is missing"]),
    "truncated video": (lambda r: _truncate(r / VIDEO), [str(VIDEO), "(truncated?)"]),
    "NaN velocity": (_nan_velocity,
                     ["'observation.velocity'", "NaN or infinite in 1 of 10 frames", "episode 0, frame 3"]),
}


@pytest.mark.parametrize("case", list(DAMAGE))
def test_damaged_dataset_is_one_line_naming_it(dataset: Path, tmp_path: Path, capsys, monkeypatch, case: str):
    damage, fragments = DAMAGE[case]
    damage(dataset)
    out = tmp_path / "out" / "relabelled"
    before = tree_state(tmp_path)
    outcome = run_cli(_relabel(dataset, out), capsys, monkeypatch)
    assert_one_line_error(outcome, str(dataset), *fragments)
    assert tree_state(tmp_path) == before


def test_a_truncated_video_is_one_line_from_a_real_process(dataset: Path, tmp_path: Path):
    """As a subprocess, so that libav's own notes (written to the process's stderr by C code) would show."""
    import subprocess
    import sys

    _truncate(dataset / VIDEO)
    before = tree_state(tmp_path)
    done = subprocess.run([sys.executable, "-m", "travdata.cli.app", *_relabel(dataset, tmp_path / "out")],
                          capture_output=True, text=True, timeout=120)
    lines = [line for line in done.stderr.splitlines() if line.strip()]
    assert done.returncode == 2 and len(lines) == 1, done.stderr
    assert lines[0].startswith("error: ") and str(VIDEO) in lines[0] and str(dataset) in lines[0]
    assert tree_state(tmp_path) == before


def test_a_dataset_named_like_markup_is_printed_as_named(converted: Path, tmp_path: Path, capsys, monkeypatch):
    dataset = tmp_path / "run[red]" / "ds[/]"
    shutil.copytree(converted, dataset)
    (dataset / "meta/info.json").unlink()
    before = tree_state(tmp_path)
    outcome = run_cli(_relabel(dataset, tmp_path / "out[bold]"), capsys, monkeypatch)
    assert_one_line_error(outcome, str(dataset), "no meta/info.json")
    assert tree_state(tmp_path) == before


@pytest.mark.parametrize(
    ("where", "extra", "why"),
    [
        ("input", ["--overwrite"], "is the input"),
        ("inside", ["--overwrite"], "is inside the input"),
        ("around", ["--overwrite"], "contains the input"),
        ("exists", [], "already exists"),
        ("not a dataset", ["--overwrite"], "not a dataset"),
    ],
)
def test_refused_out_is_one_line(dataset: Path, tmp_path: Path, capsys, monkeypatch, where, extra, why):
    out = {
        "input": dataset,
        "inside": dataset / "meta" / "relabelled",
        "around": dataset.parent,
        "exists": tmp_path / "notes",
        "not a dataset": tmp_path / "notes",
    }[where]
    (tmp_path / "notes").mkdir()
    (tmp_path / "notes" / "keep.txt").write_text("mine")
    before = tree_state(tmp_path)
    outcome = run_cli(_relabel(dataset, out, *extra), capsys, monkeypatch)
    assert_one_line_error(outcome, str(out), why)
    assert tree_state(tmp_path) == before


@pytest.mark.parametrize(
    ("extra", "fragments"),
    [
        (["--passes", "1"], ["--passes", "100000", "got 1"]),
        (["--passes", str(10**12)], ["--passes", "100000", f"got {10**12}"]),
        (["--seed", "-1"], ["--seed", "got -1"]),
    ],
)
def test_bad_relabel_options_are_refused_before_work(dataset, tmp_path, capsys, monkeypatch, extra, fragments):
    out = tmp_path / "out"
    before = tree_state(tmp_path)
    outcome = run_cli(_relabel(dataset, out, *extra, estimator="builtin"), capsys, monkeypatch)
    assert_one_line_error(outcome, *fragments)
    assert tree_state(tmp_path) == before


def test_an_inference_mode_outside_the_choices_is_a_usage_error(dataset, tmp_path, capsys, monkeypatch):
    """--inference is a choice (help and completion list it): Typer refuses a wrong one before any work."""
    out = tmp_path / "out"
    before = tree_state(tmp_path)
    outcome = run_cli(_relabel(dataset, out, "--inference", "fast", estimator="builtin"), capsys, monkeypatch)
    assert_usage_error(outcome, "--inference", "closed_form")
    assert tree_state(tmp_path) == before


def _estimator(tmp_path: Path, name: str, edit) -> Path:
    """A copy of the built-in estimator with its header or tensors edited (written as safetensors)."""
    from safetensors import safe_open
    from safetensors.numpy import load_file, save_file

    from travdata.label.estimator_file import HEADER_KEY

    source = load_estimator("builtin").path
    with safe_open(str(source), "numpy") as handle:
        head = json.loads(handle.metadata()[HEADER_KEY])
    tensors = load_file(str(source))
    edit(head, tensors)
    path = tmp_path / "est" / name
    path.parent.mkdir(parents=True, exist_ok=True)
    save_file(tensors, str(path), metadata={HEADER_KEY: json.dumps(head)})
    return path


BAD_ESTIMATORS = {
    "passes 1e12": (lambda h, t: h.update(passes=10**12), ["passes", "100000"]),
    "infinite gain": (lambda h, t: h.update(gains={"a": float("inf"), "b": 1.0}), ["gains a and b must be finite"]),
    "NaN weight": (lambda h, t: t["v_terrain.layers.0.weight"].__setitem__((0, 0), np.nan),
                   ["tensor v_terrain.layers.0.weight holds 1 non-finite"]),
    "infinite bias": (lambda h, t: t["v_flat.layers.0.bias"].__setitem__(0, np.inf),
                       ["tensor v_flat.layers.0.bias holds 1 non-finite"]),
}


@pytest.mark.parametrize("case", list(BAD_ESTIMATORS))
def test_relabel_with_a_bad_estimator_file_names_it(dataset, tmp_path, capsys, monkeypatch, case):
    edit, fragments = BAD_ESTIMATORS[case]
    est = _estimator(tmp_path, "bad[red].safetensors", edit)
    out = tmp_path / "out"
    before = tree_state(tmp_path)
    outcome = run_cli(_relabel(dataset, out, estimator=str(est)), capsys, monkeypatch)
    assert_one_line_error(outcome, str(est), *fragments)
    assert tree_state(tmp_path) == before


@pytest.mark.parametrize("case", list(BAD_ESTIMATORS))
def test_inspect_of_a_bad_estimator_file_is_one_line(tmp_path, capsys, monkeypatch, case):
    edit, fragments = BAD_ESTIMATORS[case]
    est = _estimator(tmp_path, "bad.safetensors", edit)
    outcome = run_cli(["estimator", "inspect", str(est)], capsys, monkeypatch)
    assert_one_line_error(outcome, str(est), *fragments)


def _critic(path: Path, poison: float | None = None) -> Path:
    """An rsl_rl-shaped checkpoint whose critic reads the built-in estimator's 47 inputs."""
    import torch

    from travdata.label.network import mlp_init

    net = mlp_init((47, 32, 16, 1), "elu", 0.0, seed=1)
    state = {}
    for i, (w, b) in enumerate(net.linear_layers()):
        state[f"critic.{2 * i}.weight"], state[f"critic.{2 * i}.bias"] = w, b
    if poison is not None:
        state["critic.2.weight"][0, 0] = poison
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"model_state_dict": state, "iter": 10}, path)
    return path


def _import(critic: Path, out: Path, *extra: str, flat_from: str = "builtin") -> list[str]:
    return ["estimator", "import", str(critic), "--out", str(out), "--flat-from", flat_from, *extra]


def test_import_into_a_missing_folder_creates_it(tmp_path, capsys, monkeypatch):
    critic = _critic(tmp_path / "model_100.pt")
    out = tmp_path / "new" / "deeper" / "imported.safetensors"
    outcome = run_cli(_import(critic, out), capsys, monkeypatch)
    assert outcome.exit_code == 0, outcome.stderr
    assert load_estimator(out).estimator.v_terrain.hidden_sizes == [32, 16]
    assert sorted(p.name for p in out.parent.iterdir()) == ["imported.safetensors"]


@pytest.mark.parametrize(
    ("case", "why"),
    [
        ("existing out", "already exists; choose another --out or pass --overwrite"),
        ("out is the critic", "is the input"),
        ("out is a folder", "is a folder"),
        ("NaN critic", "critic.layers.1.weight holds 1 non-finite"),
        ("infinite gain in --flat-from", "gains a and b must be finite"),
        ("passes 1e12 in --flat-from", "100000"),
    ],
)
def test_import_refusals_are_one_line_and_touch_nothing(tmp_path, capsys, monkeypatch, case, why):
    critic = _critic(tmp_path / "model[red].pt", poison=float("nan") if case == "NaN critic" else None)
    out = tmp_path / "x[red].safetensors"
    flat_from = "builtin"
    named = out
    if case == "existing out":
        out.write_bytes(b"an older estimator")
    elif case == "out is the critic":
        out = named = critic
    elif case == "out is a folder":
        out.mkdir()
    elif case == "NaN critic":
        named = critic
    elif case == "infinite gain in --flat-from":
        named = _estimator(tmp_path, "flat.safetensors", lambda h, t: h.update(gains={"a": 1.0, "b": float("inf")}))
        flat_from = str(named)
    elif case == "passes 1e12 in --flat-from":
        named = _estimator(tmp_path, "flat.safetensors", lambda h, t: h.update(passes=10**12))
        flat_from = str(named)
    before = tree_state(tmp_path)
    outcome = run_cli(_import(critic, out, flat_from=flat_from), capsys, monkeypatch)
    assert_one_line_error(outcome, str(named), why)
    assert tree_state(tmp_path) == before


def test_import_overwrite_replaces_an_existing_file(tmp_path, capsys, monkeypatch):
    critic = _critic(tmp_path / "model.pt")
    out = tmp_path / "x[red].safetensors"
    out.write_bytes(b"an older estimator")
    outcome = run_cli(_import(critic, out, "--overwrite"), capsys, monkeypatch)
    assert outcome.exit_code == 0, outcome.stderr
    assert f"wrote {out}" in outcome.stdout  # the name as given, no markup interpreted
    assert load_estimator(out).estimator.provenance["imported_critic"] == str(critic)


@pytest.mark.parametrize("which", ["--out", "--report"])
def test_fit_refuses_an_existing_output_before_any_rollout(tmp_path, capsys, monkeypatch, which):
    out, report = tmp_path / "fit[red].safetensors", tmp_path / "report.json"
    (out if which == "--out" else report).write_text("older")
    before = tree_state(tmp_path)
    outcome = run_cli(["estimator", "fit", "--out", str(out), "--report", str(report), "--episodes", "1"],
                      capsys, monkeypatch)
    assert_one_line_error(outcome, f"{which} {out if which == '--out' else report} already exists")
    assert tree_state(tmp_path) == before


@pytest.mark.parametrize(("extra", "fragment"), [
    ([], "--input-spec"),  # the builtin critic reads the builtin 47-value layout, not a spec's
    (["--critic", "fit"], "--input-spec"),
])
def test_fit_refuses_an_input_spec_for_the_builtin_critic(tmp_path, capsys, monkeypatch, extra, fragment):
    before = tree_state(tmp_path)
    args = ["estimator", "fit", "--input-spec", "legged_gym-go1", "--out", str(tmp_path / "go1.safetensors"),
            "--episodes", "3", *extra]
    outcome = run_cli(args, capsys, monkeypatch)
    assert_one_line_error(outcome, fragment)
    assert tree_state(tmp_path) == before


def test_import_takes_the_cost_window_from_flat_from_unless_given(tmp_path, capsys, monkeypatch):
    critic = _critic(tmp_path / "model.pt")
    inherited, given = tmp_path / "inherited.safetensors", tmp_path / "given.safetensors"
    assert run_cli(_import(critic, inherited), capsys, monkeypatch).exit_code == 0
    assert run_cli(_import(critic, given, "--cost-window-s", "0.5"), capsys, monkeypatch).exit_code == 0
    builtin = load_estimator("builtin").estimator.cost_window_s
    assert load_estimator(inherited).estimator.cost_window_s == builtin
    assert load_estimator(given).estimator.cost_window_s == 0.5 != builtin


def test_import_refuses_a_negative_cost_window_in_one_line_and_writes_nothing(tmp_path, capsys, monkeypatch):
    critic = _critic(tmp_path / "model.pt")
    before = tree_state(tmp_path)
    outcome = run_cli(_import(critic, tmp_path / "x.safetensors", "--cost-window-s", "-1"), capsys, monkeypatch)
    assert_one_line_error(outcome, "cost_window_s", "-1")
    assert tree_state(tmp_path) == before


def test_fit_refuses_a_negative_cost_window_before_simulating(tmp_path, capsys, monkeypatch):
    before = tree_state(tmp_path)
    out = tmp_path / "e.safetensors"
    args = ["estimator", "fit", "--method", "tracking", "--out", str(out), "--cost-window-s", "-1"]
    assert_one_line_error(run_cli(args, capsys, monkeypatch), "--cost-window-s", "-1")
    assert tree_state(tmp_path) == before
