"""`travdata estimator fit --critic FILE --input-spec legged_gym-go1`: Algorithm 1 for a legged_gym critic.

The critic is an rsl_rl-shaped 48-input checkpoint (test_legged_gym_import's builder); its inputs are built by the
preset from the simulator's feature columns, V_terrain is fine-tuned and V_flat and the gains are fitted on the
simulator's returns (a tiny budget here), and the file relabels a converted sample log whose joints are in
another order than the simulator's.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import test_legged_gym_import
import yaml
from label_builders import FPS  # noqa: F401  (sets torch to one thread for the shared test machine)
from test_legged_gym_import import LEGGED_GYM_ORDER, hand_built_obs, save_rsl_rl_checkpoint
from travdata.cli.app import app
from typer.testing import CliRunner

from travdata.errors import ConfigError
from travdata.eval.estimator_fit import (
    SIM_FEATURES,
    EstimatorFitConfig,
    critic_obs,
    fit_estimator,
    sim_columns,
    sim_feature_table,
)
from travdata.io import features as F
from travdata.label.critic_spec import bind_to_features, load_critic_spec
from travdata.label.estimator_file import load_estimator
from travdata.label.mc_dropout import plain_forward
from travdata.label.relabel import RelabelSettings, relabel_dataset
from travdata.sim import robot as R
from travdata.sim.rollout import RolloutConfig, collect_locomotion_rollouts

TINY = ["--episodes", "3", "--episode-s", "2", "--epochs", "2"]
converted = test_legged_gym_import.converted
"""The fixture of a converted 2 s sample log (joints in the Unitree SDK order) with a last_action column."""


@pytest.fixture(scope="module")
def checkpoint(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("lg_ckpt") / "model_1500.pt"
    save_rsl_rl_checkpoint(path)
    return path


@pytest.fixture(scope="module")
def fitted(checkpoint, tmp_path_factory) -> dict:
    """The estimator fitted through the CLI with the preset, loaded back."""
    out = tmp_path_factory.mktemp("lg_fit") / "go1_fit.safetensors"
    args = ["estimator", "fit", "--critic", str(checkpoint), "--input-spec", "legged_gym-go1", *TINY, "--out", str(out)]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    return {"path": out, "estimator": load_estimator(out).estimator}


def test_preset_inputs_from_the_simulator_follow_legged_gym_formulas():
    data = collect_locomotion_rollouts(RolloutConfig(n_episodes=2, episode_s=0.5))
    bound = bind_to_features(load_critic_spec("legged_gym-go1").spec, sim_feature_table(), SIM_FEATURES)
    obs = critic_obs(bound, data)
    cols = sim_columns(data.columns, data.velocity, data.episode)
    hand = hand_built_obs(cols, list(R.JOINT_NAMES))
    np.testing.assert_allclose(obs[:, :36], hand[:, :36], atol=1e-5)
    # last actions: the controller's previous joint targets in legged_gym's units and joint order
    perm = [R.JOINT_NAMES.index(n) for n in LEGGED_GYM_ORDER]
    targets = data.columns[F.LOCO_JOINT_TARGETS][:, perm]
    np.testing.assert_allclose(obs[:, 36:], (targets - R.DEFAULT_JOINT_POS[perm]) / 0.25, atol=1e-4)
    # the base velocity is the one measured when the observation is taken: the step before's, 0 at a start
    same = np.flatnonzero(data.episode[1:] == data.episode[:-1]) + 1
    np.testing.assert_allclose(obs[same, :2], 2.0 * data.velocity[same - 1, :2], atol=1e-5)
    starts = np.flatnonzero(np.r_[True, data.episode[1:] != data.episode[:-1]])
    assert np.all(obs[starts, :3] == 0.0)


def test_fit_records_the_unbound_preset_and_a_48_input_v_terrain(fitted):
    est = fitted["estimator"]
    assert est.critic_input == load_critic_spec("legged_gym-go1").spec and est.critic_input.needs_names
    assert est.v_terrain.input_size == 48 and list(est.v_terrain.hidden_sizes) == [32, 16]
    assert est.provenance["input_spec"]["source"] == "preset:legged_gym-go1"
    assert "--input-spec legged_gym-go1" in est.provenance["command"]
    assert est.provenance["v_terrain"]["steps"] > 0


def test_fit_derives_the_gains_from_this_critics_sigma(fitted):
    est = fitted["estimator"]
    assert est.gains.b == pytest.approx(est.gains.a / (3.0 * est.provenance["sigma"]["seen_test"]["p95"]))


def test_v_flat_is_on_the_simulators_reward_scale_and_b_on_this_critics_sigma(fitted, tmp_path):
    """The same budget and seeds with the builtin critic: V_flat (simulated returns against the command) is the
    same network up to each fit's flat-ground calibration constant (which depends on its V_terrain), so both
    V_terrain are fine-tuned to the returns it is fitted on; b follows each critic's sigma."""
    builtin = fit_estimator(EstimatorFitConfig(episodes=3, episode_s=2.0, epochs=2), tmp_path / "b.safetensors")
    est = fitted["estimator"]
    g = np.array([[0.5, 0.0, 0.0], [0.2, -0.2, 0.5], [0.0, 0.3, -0.4]], dtype=np.float32)
    offsets = [e.provenance["v_flat_calibration"]["offset"] for e in (est, builtin.estimator)]
    np.testing.assert_allclose(
        plain_forward(est.v_flat, g) + offsets[0], plain_forward(builtin.estimator.v_flat, g) + offsets[1], atol=1e-5
    )
    assert est.gains.b != pytest.approx(builtin.estimator.gains.b, rel=1e-3)
    assert est.provenance["v_terrain"]["r2_holdout_critic_before"] != pytest.approx(
        builtin.report["v_terrain"]["r2_holdout_critic_before"]
    )


def test_fitted_file_relabels_a_converted_log_in_its_joint_order(fitted, converted, tmp_path):
    loaded = load_estimator(fitted["path"])
    relabel_dataset(converted, tmp_path / "out", loaded, RelabelSettings(inference="closed_form"))
    frame = pd.concat([pd.read_parquet(p) for p in sorted((tmp_path / "out" / "data").glob("*/*.parquet"))])
    frame = frame.sort_values("index")
    wanted = [
        F.VELOCITY,
        F.IMU_ANGULAR_VELOCITY,
        F.IMU_ORIENTATION,
        F.ACTION,
        F.JOINT_POSITION,
        F.JOINT_VELOCITY,
        F.LOCO_LAST_ACTION,
        "traversability.value",
    ]
    cols = {n: np.stack(frame[n].to_numpy()).astype(np.float64) for n in wanted}
    names = json.loads((converted / "meta" / "info.json").read_text())["features"][F.JOINT_POSITION]["names"]
    obs = hand_built_obs(cols, names).astype(np.float32)
    est = loaded.estimator
    expected = plain_forward(est.v_flat, cols[F.ACTION].astype(np.float32)) - plain_forward(est.v_terrain, obs)
    np.testing.assert_allclose(cols["traversability.value"], expected, atol=2e-5)


@pytest.mark.parametrize("critic", ["builtin", "fit"])
def test_input_spec_is_refused_for_the_simulators_own_critics(critic):
    with pytest.raises(ConfigError, match="--input-spec is for a critic file"):
        EstimatorFitConfig(critic=critic, input_spec="legged_gym-go1")


def test_a_48_input_critic_without_its_spec_is_refused_before_simulating(checkpoint, tmp_path):
    out = tmp_path / "est.safetensors"
    with pytest.raises(ConfigError, match=r"reads 48 inputs but the builtin layout builds 47.*--input-spec"):
        fit_estimator(EstimatorFitConfig(critic=str(checkpoint), episodes=3, episode_s=2.0), out)
    assert not out.exists()


def test_a_spec_reading_a_column_the_simulator_lacks_names_it(checkpoint, tmp_path):
    spec = tmp_path / "imu.yaml"
    blocks = [{"feature": F.IMU_LINEAR_ACCELERATION, "size": 3}, {"constant": [0.0] * 45}]
    spec.write_text(yaml.safe_dump({"format": "travdata.critic_input_spec", "format_version": 1, "blocks": blocks}))
    out = tmp_path / "est.safetensors"
    with pytest.raises(ConfigError, match=f"imu.yaml: the simulator has no {F.IMU_LINEAR_ACCELERATION} "):
        fit_estimator(EstimatorFitConfig(critic=str(checkpoint), input_spec=str(spec), episodes=3), out)
    assert not out.exists()
