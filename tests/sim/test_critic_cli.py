"""`travdata sim fit-critic` and `travdata sim track` through the Typer app, and once as a real process."""

from __future__ import annotations

import json
import subprocess
import sys

from travdata.cli.app import app
from typer.testing import CliRunner

from travdata.sim.critic import CRITIC_INPUT_SIZE, critic_recipe, load_critic


def test_fit_critic_writes_a_loadable_critic_with_its_recipe(tmp_path) -> None:
    out = tmp_path / "v.safetensors"
    args = ["sim", "fit-critic", "--out", str(out), "--episodes", "3", "--episode-seconds", "1", "--epochs", "1"]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    critic = load_critic(out)
    assert critic.input_size == CRITIC_INPUT_SIZE
    recipe = critic_recipe(out)
    assert recipe["fit_config"]["rollout"]["n_episodes"] == 3
    assert "--episodes 3" in recipe["command"]
    assert json.loads(out.with_suffix(".json").read_text()) == recipe


def test_track_reports_flat_and_slippery_ground(tmp_path) -> None:
    report = tmp_path / "track.json"
    args = [
        "sim",
        "track",
        "--friction",
        "1.0",
        "--friction",
        "0.1",
        "--seconds",
        "2",
        "--walk-seconds",
        "4",
        "-o",
        str(report),
    ]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    data = json.loads(report.read_text())
    assert set(data) == {"1.0", "0.1"}
    flat, slippery = data["1.0"]["summary"], data["0.1"]["summary"]
    assert flat["n_commands"] == len(data["1.0"]["results"]) >= 10
    assert slippery["lin_rmse_m_s"] > flat["lin_rmse_m_s"]
    assert data["0.1"]["random_walk"]["summary"]["n_commands"] == 3
    assert "lin RMSE" in result.output


def test_track_help_runs_as_a_real_process() -> None:
    result = subprocess.run(
        [sys.executable, "-m", "travdata.cli.app", "sim", "track", "--help"],
        capture_output=True,
        text=True,
        check=False,
        timeout=120,
    )
    assert result.returncode == 0, result.stderr
    assert "--friction" in result.stdout
