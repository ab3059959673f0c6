"""One overwrite rule for every command that writes: an existing output is refused without --overwrite.

Each case puts a file of the user's where the command would write, runs the real entry point without
--overwrite, and checks the one error line (naming the file and --overwrite), exit status 2, and that nothing
under the folder changed. Refusals come before any simulation or fitting, so every case is quick.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from bad_input_helpers import assert_one_line_error, run_cli, tree_state

# command (with {out} for the output's path and {tmp} for the test folder), the existing output's name
CASES = {
    "sim view": (["sim", "view", "-o", "{out}"], "scene.png"),
    "sim record": (["sim", "record", "--seconds", "0.2", "-o", "{out}"], "run.mcap"),
    "sim record scene file": (["sim", "record", "--seconds", "0.2", "-o", "{tmp}/run.mcap"], "run.mcap.scene.json"),
    "sim track": (["sim", "track", "--friction", "1", "--seconds", "1", "--walk-seconds", "0", "-o", "{out}"],
                  "track.json"),
    "sim fit-critic": (["sim", "fit-critic", "--episodes", "3", "--epochs", "1", "-o", "{out}"], "v.safetensors"),
    "sim fit-critic recipe": (["sim", "fit-critic", "--episodes", "3", "--epochs", "1", "-o", "{tmp}/v.safetensors"],
                              "v.json"),
    "estimator fit": (["estimator", "fit", "--method", "tracking", "-o", "{out}"], "est.safetensors"),
    "estimator import": (["estimator", "import", "{tmp}/critic.pt", "--flat-from", "builtin", "-o", "{out}"],
                         "est.safetensors"),
    "relabel plot": (["relabel", "plot", "{tmp}/dataset", "-o", "{tmp}"], "cost_map.png"),
    "quickstart": (["quickstart", "--seconds", "1", "-o", "{tmp}"], "train_human.mcap"),
    "sample-log": (["convert", "sample-log", "--seconds", "1", "-o", "{out}"], "s.mcap"),
}


@pytest.mark.parametrize("case", CASES)
def test_an_existing_output_is_refused_without_overwrite(tmp_path: Path, capsys, monkeypatch, case: str) -> None:
    template, name = CASES[case]
    existing = tmp_path / name
    existing.write_bytes(b"the user's own file")
    (tmp_path / "critic.pt").write_bytes(b"not read: the output is checked first")
    args = [a.format(out=existing, tmp=tmp_path) for a in template]
    before = tree_state(tmp_path)
    outcome = run_cli(args, capsys, monkeypatch)
    assert_one_line_error(outcome, str(existing), "already exists", "--overwrite")
    assert tree_state(tmp_path) == before


def test_relabel_plot_refuses_a_folder_inside_the_dataset(tmp_path: Path, capsys, monkeypatch) -> None:
    dataset = tmp_path / "dataset"
    (dataset / "meta").mkdir(parents=True)
    before = tree_state(tmp_path)
    outcome = run_cli(["relabel", "plot", dataset, "-o", dataset / "plots", "--overwrite"], capsys, monkeypatch)
    assert_one_line_error(outcome, str(dataset / "plots"), "inside the input")
    assert tree_state(tmp_path) == before


@pytest.mark.parametrize("given", [["OUT", "--out"], []])
def test_sample_log_takes_out_once(tmp_path: Path, capsys, monkeypatch, given: list[str]) -> None:
    args = {"OUT": [tmp_path / "a.mcap"], "--out": ["--out", tmp_path / "b.mcap"]}
    outcome = run_cli(["convert", "sample-log", *(a for g in given for a in args[g]), "--seconds", "1"], capsys,
                      monkeypatch)
    assert_one_line_error(outcome, "OUT or --out/-o")
    assert tree_state(tmp_path) == {str(tmp_path): None}


JSON_CASES = {
    "convert logs": ["convert", "logs", "{tmp}/s.mcap", "-o", "{out}", "--json"],
    "relabel rewards": ["relabel", "rewards", "{tmp}/s.mcap", "-e", "builtin", "-o", "{out}", "--json"],
    "sim record": ["sim", "record", "--seconds", "0.2", "-o", "{out}", "--json"],
    "estimator fit": ["estimator", "fit", "--method", "tracking", "-o", "{out}", "--json"],
}


@pytest.mark.parametrize("case", JSON_CASES)
def test_with_json_a_refused_output_is_still_the_only_line(tmp_path: Path, capsys, monkeypatch, case: str) -> None:
    """With --json, progress goes to stderr; the output is checked before it starts, so the error stands alone."""
    from travdata.io.convert.sample_log import SampleLogSpec, write_sample_log

    write_sample_log(tmp_path / "s.mcap", "mcap", SampleLogSpec(duration_s=1.0))
    existing = tmp_path / "existing.out"
    existing.write_bytes(b"the user's own file")
    before = tree_state(tmp_path)
    outcome = run_cli([a.format(out=existing, tmp=tmp_path) for a in JSON_CASES[case]], capsys, monkeypatch)
    assert_one_line_error(outcome, str(existing), "--overwrite")
    assert outcome.stdout == "" and tree_state(tmp_path) == before
