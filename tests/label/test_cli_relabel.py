"""`travdata relabel rewards|plot` and `travdata estimator import|inspect` through Typer, and once as a process."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import torch
from label_builders import value_estimator
from travdata.cli.app import app
from typer.testing import CliRunner

from travdata.label.estimator_file import load_estimator
from travdata.label.mc_dropout import plain_forward


def _run(*args):
    return CliRunner().invoke(app, [str(a) for a in args])


def test_rewards_then_plot_write_a_dataset_and_two_pngs(dataset_root, estimator_path, tmp_path):
    out = tmp_path / "relabelled"
    result = _run(
        "relabel",
        "rewards",
        dataset_root,
        "--estimator",
        estimator_path,
        "--out",
        out,
        "--w-terrain",
        "0.25",
        "--inference",
        "closed_form",
    )
    assert result.exit_code == 0, result.output
    assert "mean T" in result.output and (out / "meta" / "info.json").is_file()
    record = (out / "meta" / "travdata_relabel.json").read_text()
    assert '"inference": "closed_form"' in record and '"terrain": 0.25' in record
    plots = tmp_path / "plots"
    result = _run("relabel", "plot", out, "--out", plots, "--episode", "1")
    assert result.exit_code == 0, result.output
    for name in ("cost_over_time.png", "cost_map.png"):
        data = (plots / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 5000


def test_import_wraps_an_rsl_rl_checkpoint_as_v_terrain(tmp_path, estimator_path):
    from torch import nn

    torch.manual_seed(0)
    critic = nn.Sequential(nn.Linear(47, 32), nn.ELU(), nn.Linear(32, 16), nn.ELU(), nn.Linear(16, 1))
    ckpt = tmp_path / "model_1000.pt"
    torch.save({"model_state_dict": {f"critic.{k}": v for k, v in critic.state_dict().items()}, "iter": 1000}, ckpt)
    out = tmp_path / "imported.safetensors"
    result = _run("estimator", "import", ckpt, "--out", out, "--flat-from", estimator_path, "--dropout", "0.2")
    assert result.exit_code == 0, result.output
    est = load_estimator(out).estimator
    assert est.v_terrain.dropout_p == 0.2 and est.provenance["fine_tuned"] is False
    x = np.random.default_rng(0).normal(size=(20, 47)).astype(np.float32)
    with torch.no_grad():
        expected = critic(torch.from_numpy(x)).numpy()[:, 0]
    np.testing.assert_allclose(plain_forward(est.v_terrain, x), expected, rtol=1e-5, atol=1e-6)
    result = _run("estimator", "inspect", out)
    assert result.exit_code == 0 and load_estimator(out).sha256 in result.output


def test_missing_features_exit_2_with_one_line_naming_them(tmp_path):
    """As a real process: the console script turns the FeatureSpecError into a message and exit status 2."""
    from label_builders import make_dataset

    root = make_dataset(tmp_path / "plain", episodes=1, frames=6, with_video=False)
    est = tmp_path / "est.safetensors"
    spec_needs_more = value_estimator()
    spec_needs_more.save(est)
    # rename a needed column away by pointing T_track at a feature the dataset lacks
    from dataclasses import replace

    from travdata.label.compose import TrackSpec

    replace(spec_needs_more, track=TrackSpec(measured="observation.odometry.twist")).save(est)
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "travdata.cli.app",
            "relabel",
            "rewards",
            str(root),
            "-e",
            str(est),
            "-o",
            str(tmp_path / "out"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 2, proc.stderr
    assert "missing feature 'observation.odometry.twist'" in proc.stderr
    assert not (tmp_path / "out").exists()


def test_estimator_fit_command_writes_the_file_and_report(tmp_path):
    out, report = tmp_path / "est.safetensors", tmp_path / "fit.json"
    result = _run(
        "estimator", "fit", "--method", "sysid", "--episodes", "3", "--episode-s", "2", "--out", out, "--report", report
    )
    assert result.exit_code == 0, result.output
    assert load_estimator(out).estimator.method == "sysid"
    assert '"r2_friction_test"' in report.read_text()


def test_rewards_json_holds_the_summary_and_lerobot_bars_stay_off(dataset_root, estimator_path, tmp_path):
    """As a real process: stdout is the JSON alone; stderr has travdata's progress lines but no tqdm bar."""
    import json

    out = tmp_path / "relabelled"
    proc = subprocess.run(
        [sys.executable, "-m", "travdata.cli.app", "relabel", "rewards", str(dataset_root), "-e", str(estimator_path),
         "-o", str(out), "--json"],
        capture_output=True, text=True, timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    record = json.loads((out / "meta" / "travdata_relabel.json").read_text())
    info = json.loads((out / "meta" / "info.json").read_text())
    assert doc["summary"] == record["summary"] and doc["frames"] == info["total_frames"] == record["summary"]["frames"]
    assert doc["episodes"] == info["total_episodes"] and doc["estimator"]["sha256"] == load_estimator(
        str(estimator_path)).sha256
    assert "relabelling" in proc.stderr
    assert "%|" not in proc.stderr and "it/s" not in proc.stderr, proc.stderr  # tqdm's bar and rate


def test_plot_writes_the_files_it_names_and_replaces_them_only_with_overwrite(dataset_root, estimator_path,
                                                                             tmp_path):
    from travdata.cli.relabel import PLOT_FILES

    out = tmp_path / "relabelled"
    assert _run("relabel", "rewards", dataset_root, "-e", estimator_path, "-o", out).exit_code == 0
    plots = tmp_path / "plots"
    first = _run("relabel", "plot", out, "-o", plots)
    assert first.exit_code == 0, first.output
    assert sorted(p.name for p in plots.iterdir()) == sorted(PLOT_FILES)
    before = {name: (plots / name).read_bytes() for name in PLOT_FILES}
    refused = _run("relabel", "plot", out, "-o", plots, "--episode", "0")
    assert refused.exit_code != 0 and "--overwrite" in str(refused.exception)
    assert {name: (plots / name).read_bytes() for name in PLOT_FILES} == before
    replaced = _run("relabel", "plot", out, "-o", plots, "--episode", "0", "--overwrite")
    assert replaced.exit_code == 0, replaced.output
    assert (plots / "cost_over_time.png").read_bytes() != before["cost_over_time.png"]  # one episode, not all


def test_import_json_names_the_network_it_wrapped(tmp_path, estimator_path):
    import json

    from torch import nn

    critic = nn.Sequential(nn.Linear(47, 16), nn.ELU(), nn.Linear(16, 1))
    ckpt = tmp_path / "model.pt"
    torch.save({"model_state_dict": {f"critic.{k}": v for k, v in critic.state_dict().items()}}, ckpt)
    out = tmp_path / "imported.safetensors"
    result = CliRunner().invoke(app, ["estimator", "import", str(ckpt), "-o", str(out), "--flat-from",
                                      str(estimator_path), "--activation", "elu", "--json"])
    assert result.exit_code == 0, result.output
    doc = json.loads(result.stdout)
    assert doc["sha256"] == load_estimator(str(out)).sha256
    assert doc["v_terrain"] == {"input_size": 47, "hidden_sizes": [16], "dropout": 0.1}
