"""`travdata estimator import --input-spec`: a legged_gym critic imported with the preset, through the real CLI."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch
from bad_input_helpers import run_cli
from torch import nn

from travdata.label.critic_spec import load_critic_spec, preset_path
from travdata.label.estimator_file import load_estimator


def rsl_rl_checkpoint(path: Path, obs: int = 48, seed: int = 3) -> Path:
    """An rsl_rl OnPolicyRunner.save-shaped checkpoint: model_state_dict with critic.<i>.* of Linear/ELU."""
    torch.manual_seed(seed)
    critic = nn.Sequential(nn.Linear(obs, 16), nn.ELU(), nn.Linear(16, 8), nn.ELU(), nn.Linear(8, 1))
    actor = nn.Sequential(nn.Linear(obs, 16), nn.ELU(), nn.Linear(16, 12))
    state = {f"critic.{k}": v for k, v in critic.state_dict().items()}
    state.update({f"actor.{k}": v for k, v in actor.state_dict().items()}, std=torch.ones(12))
    torch.save({"model_state_dict": state, "optimizer_state_dict": {}, "iter": 1500, "infos": None}, path)
    return path


def test_import_with_the_preset_records_it_for_relabel(tmp_path, capsys, monkeypatch) -> None:
    ckpt = rsl_rl_checkpoint(tmp_path / "model_1500.pt")
    out = tmp_path / "est" / "go1.safetensors"
    outcome = run_cli(["estimator", "import", ckpt, "--input-spec", "legged_gym-go1", "--flat-from", "nominal",
                       "-o", out, "--json"], capsys, monkeypatch)
    assert outcome.exit_code == 0, outcome.stderr
    doc = json.loads(outcome.stdout)
    assert doc["input_spec"] == "preset:legged_gym-go1" and doc["v_terrain"]["input_size"] == 48
    est = load_estimator(out).estimator
    assert est.critic_input == load_critic_spec("legged_gym-go1").spec
    assert est.gains.b == pytest.approx(doc["gains"]["b"]) and est.v_flat.input_size == 3


def test_a_spec_file_and_a_flat_from_file_made_for_the_same_spec_are_reused(tmp_path, capsys, monkeypatch) -> None:
    ckpt = rsl_rl_checkpoint(tmp_path / "model.pt")
    spec = tmp_path / "my_spec.yaml"
    spec.write_text(preset_path("legged_gym-go1").read_text())  # a user's copy of the preset
    first, second = tmp_path / "a.safetensors", tmp_path / "b.safetensors"
    assert run_cli(["estimator", "import", ckpt, "--input-spec", spec, "--flat-from", "nominal", "-o", first],
                   capsys, monkeypatch).exit_code == 0
    outcome = run_cli(["estimator", "import", ckpt, "--input-spec", spec, "--flat-from", first, "--gain-b", "3.5",
                       "-o", second], capsys, monkeypatch)
    assert outcome.exit_code == 0, outcome.stderr
    assert f"input spec {spec}" in outcome.stdout
    a, b = load_estimator(first).estimator, load_estimator(second).estimator
    assert b.critic_input == a.critic_input and b.gains.a == a.gains.a and b.gains.b == 3.5
    assert [w.tolist() for w, _ in b.v_flat.linear_layers()] == [w.tolist() for w, _ in a.v_flat.linear_layers()]


def test_import_runs_as_a_real_subprocess(tmp_path) -> None:
    ckpt = rsl_rl_checkpoint(tmp_path / "model.pt")
    out = tmp_path / "go1.safetensors"
    proc = subprocess.run(
        [sys.executable, "-m", "travdata.cli.app", "estimator", "import", str(ckpt), "--input-spec",
         "legged_gym-go1", "--flat-from", "nominal", "-o", str(out)],
        capture_output=True, text=True, timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert "V_terrain 48-16-8-1" in proc.stdout and "input spec preset:legged_gym-go1" in proc.stdout
    assert out.is_file()
