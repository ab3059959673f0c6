"""The shipped critic V^c: file format, input layout, TD(lambda) targets, fitting, and its terrain sensitivity."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest
from safetensors.torch import load_file

from travdata.errors import EstimatorError
from travdata.sim import robot as R
from travdata.sim.controller import TrotController
from travdata.sim.critic import (
    CRITIC_INPUT_SIZE,
    Critic,
    CriticFitConfig,
    builtin_critic_path,
    critic_recipe,
    fit_critic,
    lambda_returns,
    load_builtin_critic,
    load_critic,
)
from travdata.sim.critic_input import RobotState, critic_input_from_sim, default_spec
from travdata.sim.rollout import RolloutConfig, collect_locomotion_rollouts


@pytest.fixture(scope="module")
def critic() -> Critic:
    return load_builtin_critic()


def test_shipped_critic_is_an_rsl_rl_style_safetensors_file() -> None:
    tensors = load_file(str(builtin_critic_path()))
    weights = sorted(k for k in tensors if k.endswith(".weight"))
    assert weights == ["critic.0.weight", "critic.2.weight", "critic.4.weight"]
    assert tensors["critic.0.weight"].shape[1] == CRITIC_INPUT_SIZE == default_spec().size
    assert tensors["critic.4.weight"].shape[0] == 1
    assert builtin_critic_path().stat().st_size < 1_000_000


def test_shipped_recipe_documents_input_and_reproduction() -> None:
    path = builtin_critic_path()
    recipe = critic_recipe(path)
    assert recipe["input_spec"] == default_spec().to_list()
    assert recipe["input_size"] == CRITIC_INPUT_SIZE
    assert recipe["command"].startswith("travdata sim fit-critic")
    assert json.loads(path.with_suffix(".json").read_text()) == recipe


def test_loading_a_non_safetensors_file_names_it(tmp_path) -> None:
    bad = tmp_path / "critic.safetensors"
    bad.write_bytes(b"not a tensor file")
    with pytest.raises(EstimatorError, match=r"critic\.safetensors"):
        load_critic(bad)


def test_critic_input_layout_at_the_standing_pose() -> None:
    model = mujoco.MjModel.from_xml_string(R.robot_mjcf())
    data = mujoco.MjData(model)
    R.reset_to_stand(model, data)
    obs = critic_input_from_sim(RobotState(model), data, (0.5, -0.2, 1.0), R.DEFAULT_JOINT_POS, 0.25)
    assert obs.shape == (CRITIC_INPUT_SIZE,)
    np.testing.assert_allclose(obs[0:3], 0.0, atol=1e-6)  # at rest
    np.testing.assert_allclose(obs[3:6], (0.0, 0.0, -1.0), atol=1e-6)  # level trunk
    np.testing.assert_allclose(obs[6:9], (1.0, -0.4, 0.25), atol=1e-6)  # command scaled 2, 2, 0.25
    np.testing.assert_allclose(obs[9:21], 0.0, atol=1e-6)  # joints at the default pose
    np.testing.assert_allclose(obs[33:45], 0.0, atol=1e-6)  # targets at the default pose
    np.testing.assert_allclose(obs[45:47], (1.0, 0.0), atol=1e-6)  # phase 0.25 -> (sin, cos)


def _mean_value(critic: Critic, command: tuple[float, float, float], friction: float) -> float:
    model = mujoco.MjModel.from_xml_string(R.robot_mjcf(floor_friction=friction))
    data = mujoco.MjData(model)
    R.reset_to_stand(model, data)
    ctrl = TrotController(model)
    ctrl.reset(data)
    state = RobotState(model)
    obs = []
    for k in range(150):  # 3 s; average over the last 2 s
        if k >= 50:
            obs.append(critic_input_from_sim(state, data, command, ctrl.joint_targets, ctrl.gait_phase))
        ctrl.step(data, command)
    return float(critic.values(np.stack(obs)).mean())


@pytest.mark.parametrize(
    ("command", "friction"),
    [((0.6, 0.0, 0.0), 0.1), ((0.8, 0.0, 0.0), 0.075), ((0.5, 0.2, 0.5), 0.05)],
)
def test_value_is_lower_on_slippery_ground(
    critic: Critic, command: tuple[float, float, float], friction: float
) -> None:
    flat = _mean_value(critic, command, 1.0)
    slippery = _mean_value(critic, command, friction)
    assert slippery < 0.7 * flat  # pools cost the critic at least 30 % of its value


@pytest.fixture(scope="module")
def falling_rollouts():
    """Rollouts pushed hard enough that every episode ends in a fall."""
    return collect_locomotion_rollouts(
        RolloutConfig(n_episodes=2, episode_s=2.0, push_prob_per_s=10.0, push_speed_m_s=1.5, seed=0)
    )


def test_lambda_one_gives_monte_carlo_returns(falling_rollouts) -> None:
    values = np.random.default_rng(0).normal(size=falling_rollouts.n_steps)
    np.testing.assert_allclose(
        lambda_returns(falling_rollouts, values, 0.99, 1.0), falling_rollouts.discounted_returns(0.99, values)
    )


def test_falls_do_not_bootstrap(falling_rollouts) -> None:
    assert falling_rollouts.terminated.any()
    values = np.full(falling_rollouts.n_steps, 100.0)
    targets = lambda_returns(falling_rollouts, values, 0.99, 0.95)
    last = np.flatnonzero(falling_rollouts.terminated)
    np.testing.assert_allclose(targets[last], falling_rollouts.reward[last])


def test_fit_beats_a_constant_prediction() -> None:
    config = CriticFitConfig(
        rollout=RolloutConfig(n_episodes=8, episode_s=3.0, seed=5),
        hidden=(64, 64),
        epochs=20,
        batch_size=64,
        td_rounds=2,
    )
    model, report = fit_critic(config)
    assert report.val_rmse < report.target_std
    assert model.values(np.zeros((2, CRITIC_INPUT_SIZE))).shape == (2,)
