"""`--json` on every command that prints a summary: stdout is one JSON document holding the summary's numbers.

Each command runs through the console-script entry point (`run_cli`), which keeps stdout and stderr apart: the
JSON must parse from stdout alone (progress goes to stderr), and its numbers must match what the command wrote.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from bad_input_helpers import run_cli
from travdata.cli.output import jsonable

import travdata.eval.benchmark as benchmark
from travdata.io.convert.convert_many import read_provenance
from travdata.io.convert.sample_log import SampleLogSpec, write_sample_log


def _json(args: list, capsys, monkeypatch) -> tuple[dict, str]:
    """Run `travdata ARGS`; returns (stdout parsed as JSON, stderr). Fails on a non-zero exit."""
    outcome = run_cli(args, capsys, monkeypatch)
    assert outcome.exit_code == 0, outcome.stderr
    return json.loads(outcome.stdout), outcome.stderr


def test_convert_logs_json_matches_the_dataset(tmp_path: Path, capsys, monkeypatch) -> None:
    log = write_sample_log(tmp_path / "s.mcap", "mcap", SampleLogSpec(duration_s=2.0))
    out = tmp_path / "ds"
    doc, stderr = _json(["convert", "logs", log, "-o", out, "--executor", "inline", "--json"], capsys, monkeypatch)
    info = json.loads((out / "meta" / "info.json").read_text())
    assert doc["out"] == str(out) and doc["frames"] == info["total_frames"] > 0
    assert doc["episodes"] == info["total_episodes"]
    (summary,) = doc["logs"]
    assert summary == read_provenance(out)["logs"][0]  # the summary meta/travdata.json records
    assert "all logs" in stderr  # the progress went to stderr


def test_sim_record_json_counts_what_the_log_holds(tmp_path: Path, capsys, monkeypatch) -> None:
    log = tmp_path / "run.mcap"
    doc, _ = _json(["sim", "record", "-o", log, "--seconds", "1", "--scene", "sparse", "--json"], capsys, monkeypatch)
    assert doc["path"] == str(log) and doc["scene"] == "sparse" and doc["format"] == "mcap"
    inventory, _ = _json(["convert", "inspect", log, "--json"], capsys, monkeypatch)
    counts = {t["topic"]: t["count"] for t in inventory[0]["topics"]}
    assert doc["messages"] == counts
    sidecar = json.loads(Path(doc["scene_file"]).read_text())
    assert doc["seconds"] == pytest.approx(sidecar["seconds"]) and len(sidecar["scene"]["goals"]) == doc["goals"]


def test_sim_track_json_is_the_report_it_writes_with_out(tmp_path: Path, capsys, monkeypatch) -> None:
    report = tmp_path / "track.json"
    args = ["sim", "track", "--friction", "1.0", "--seconds", "2", "--walk-seconds", "0", "-o", report, "--json"]
    doc, stderr = _json(args, capsys, monkeypatch)
    assert doc == json.loads(report.read_text())
    flat = doc["1.0"]
    assert flat["summary"]["n_commands"] == len(flat["results"]) >= 10 and "random_walk" not in flat
    assert "tracking trials" in stderr


def test_sim_fit_critic_json_is_the_recipe_s_report(tmp_path: Path, capsys, monkeypatch) -> None:
    from travdata.sim.critic import critic_recipe

    out = tmp_path / "v.safetensors"
    args = ["sim", "fit-critic", "-o", out, "--episodes", "3", "--episode-seconds", "1", "--epochs", "1", "--json"]
    doc, stderr = _json(args, capsys, monkeypatch)
    recipe = critic_recipe(out)  # NaN there (3 episodes hold no slippery one) is null in strict JSON
    assert doc["fit_report"] == jsonable(recipe["fit_report"]) and doc["size_bytes"] == out.stat().st_size
    assert doc["recipe_file"] == str(out.with_suffix(".json"))
    assert "rollouts: 3 episodes" in stderr and "TD(lambda) fit" in stderr


def test_estimator_fit_and_inspect_json(tmp_path: Path, capsys, monkeypatch) -> None:
    from travdata.label.estimator_file import load_estimator

    out = tmp_path / "track.safetensors"
    doc, _ = _json(["estimator", "fit", "--method", "tracking", "-o", out, "--json"], capsys, monkeypatch)
    loaded = load_estimator(str(out))
    assert doc["sha256"] == loaded.sha256 and doc["report"] == loaded.estimator.provenance
    inspected, _ = _json(["estimator", "inspect", out, "--json"], capsys, monkeypatch)
    assert inspected == {"path": str(loaded.path), "sha256": loaded.sha256, "header": loaded.estimator.header()}


def test_benchmark_json_gives_the_files_runs_and_every_arm_s_metrics(tmp_path: Path, capsys, monkeypatch) -> None:
    """The metrics are report.seed_values' (the numbers report.md is made of); the results format belongs to the
    benchmark, so they are stubbed here: what is checked is that the summary carries them and the run's totals."""
    from travdata.eval.benchmark import report

    out = tmp_path / "bench"
    fake = {"study": "methods", "seeds": 2, "profile": {"name": "tiny"}, "wall_s": 12.5, "runs": [{}, {}, {}]}
    per_seed = {"methods": {"rlpd": {"sparse": {"speed_m_s": [0.5, 0.75], "collisions": [1.0, None]}}}}
    monkeypatch.setattr(benchmark, "run_benchmark", lambda config, progress=None: fake)
    monkeypatch.setattr(report, "seed_values", lambda doc: per_seed if doc is fake else {})
    doc, _ = _json(["benchmark", "methods", "--profile", "tiny", "-o", out, "--json"], capsys, monkeypatch)
    assert doc == {"results_file": str(out / "results.json"), "report_file": str(out / "report.md"),
                   "study": "methods", "seeds": 2, "profile": "tiny", "runs": 3, "wall_s": 12.5, "metrics": per_seed}


def test_quickstart_json_holds_the_log_and_dataset_summaries(tmp_path: Path, capsys, monkeypatch) -> None:
    out = tmp_path / "qs"
    doc, _ = _json(["quickstart", "-o", out, "--seconds", "2", "--json"], capsys, monkeypatch)
    info = json.loads((out / "dataset" / "meta" / "info.json").read_text())
    assert doc["dataset"]["frames"] == info["total_frames"] > 0
    assert Path(doc["log"]["path"]).is_file() and doc["log"]["seconds"] == pytest.approx(2.0, abs=0.05)
    assert Path(doc["picture"]).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
