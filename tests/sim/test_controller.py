"""The 50 Hz trot: leg inverse kinematics, velocity tracking on flat ground, degradation on slippery ground."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from travdata.errors import ConfigError
from travdata.sim import robot as R
from travdata.sim.controller import COMMAND_HIGH, COMMAND_LOW, TrotConfig, TrotController, clamp_command, leg_ik
from travdata.sim.scene import POOL_FRICTION_RANGE
from travdata.sim.tracking import track_command, track_random_walk

FLAT_RMSE_LIMIT_M_S = 0.1
"""Issue target; measured 0.024-0.085 m/s per command (pooled 0.048) with `travdata sim track`."""


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_leg_ik_inverts_mujoco_forward_kinematics(seed: int) -> None:
    model = mujoco.MjModel.from_xml_string(R.robot_mjcf())
    data = mujoco.MjData(model)
    R.reset_to_stand(model, data)
    rng = np.random.default_rng(seed)
    q = R.DEFAULT_JOINT_POS + rng.uniform(-0.3, 0.3, size=12)
    data.qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
    data.qpos[R.joint_qpos_indices(model)] = q
    mujoco.mj_kinematics(model, data)
    trunk = data.xpos[model.body(R.TRUNK_BODY).id]
    feet = np.stack([data.geom_xpos[model.geom(g).id] for g in R.FOOT_GEOMS]) - trunk
    hips = np.stack([R.GEOMETRY.hip_position(i) for i in range(4)])
    np.testing.assert_allclose(leg_ik(feet - hips).reshape(-1), q, atol=1e-9)


def test_command_is_clamped_to_the_documented_range() -> None:
    np.testing.assert_allclose(clamp_command((2.0, -1.0, 5.0)), (COMMAND_HIGH[0], COMMAND_LOW[1], COMMAND_HIGH[2]))
    with pytest.raises(ConfigError, match="3 values"):
        clamp_command((0.1, 0.2))


def test_control_period_must_divide_into_physics_steps() -> None:
    model = mujoco.MjModel.from_xml_string(R.robot_mjcf(timestep_s=0.0015))
    with pytest.raises(ConfigError, match="multiple"):
        TrotController(model, TrotConfig(control_dt_s=0.02))


def test_step_advances_20_ms_and_the_gait_phase() -> None:
    model = mujoco.MjModel.from_xml_string(R.robot_mjcf())
    data = mujoco.MjData(model)
    R.reset_to_stand(model, data)
    ctrl = TrotController(model)
    ctrl.reset(data)
    ctrl.step(data, (0.3, 0.0, 0.0))
    assert data.time == pytest.approx(0.02)
    assert ctrl.gait_phase == pytest.approx(0.02 / ctrl.config.period_s)
    assert ctrl.joint_targets.shape == (12,)
    assert not np.allclose(ctrl.joint_targets, R.DEFAULT_JOINT_POS)


@pytest.mark.parametrize(
    "command",
    [(0.0, 0.0, 0.0), (0.8, 0.0, 0.0), (-0.3, 0.0, 0.0), (0.0, 0.3, 0.0), (0.0, 0.0, -1.0), (0.8, 0.0, 0.5)],
)
def test_tracks_command_on_flat_ground(command: tuple[float, float, float]) -> None:
    result = track_command(command, friction=1.0, seconds=3.0)
    assert not result.fell
    assert result.lin_rmse_m_s < FLAT_RMSE_LIMIT_M_S
    assert result.yaw_rmse_rad_s < 0.2


@pytest.mark.parametrize("friction", POOL_FRICTION_RANGE)
@pytest.mark.parametrize("command", [(0.8, 0.0, 0.0), (0.5, -0.2, -0.5)])
def test_slippery_ground_degrades_tracking(friction: float, command: tuple[float, float, float]) -> None:
    flat = track_command(command, friction=1.0, seconds=3.0)
    slippery = track_command(command, friction=friction, seconds=3.0)
    assert slippery.lin_rmse_m_s > 2.0 * flat.lin_rmse_m_s
    assert slippery.lin_rmse_m_s > FLAT_RMSE_LIMIT_M_S
    assert slippery.shake_rad_s > 2.0 * flat.shake_rad_s
    assert slippery.slip_m_s > 2.0 * flat.slip_m_s


@pytest.mark.parametrize("seed", [0, 1])
def test_slippery_ground_degrades_planner_like_driving(seed: int) -> None:
    flat = track_random_walk(1.0, seconds=15.0, seed=seed)
    slippery = track_random_walk(POOL_FRICTION_RANGE[1], seconds=15.0, seed=seed)
    assert not flat.fell and flat.lin_rmse_m_s < FLAT_RMSE_LIMIT_M_S
    assert slippery.lin_rmse_m_s > 1.3 * flat.lin_rmse_m_s  # measured 2.2x (seed 0), 1.8x (seed 1)
    assert slippery.shake_rad_s > 2.0 * flat.shake_rad_s  # measured 4x, 2.5x


@pytest.mark.parametrize("command", [(0.5, 0.0, 0.0), (0.4, 0.1, 0.3), (0.0, 0.0, 0.8)])
def test_the_slipperiest_pool_is_crossed_at_moderate_speed_without_falling(command: tuple[float, float, float]) -> None:
    result = track_command(command, friction=POOL_FRICTION_RANGE[0], seconds=4.0)
    assert not result.fell
    assert result.slip_m_s > 2.0 * track_command(command, friction=1.0, seconds=4.0).slip_m_s  # it does slip


def test_planner_like_driving_on_the_slipperiest_pool_does_not_fall() -> None:
    assert not track_random_walk(POOL_FRICTION_RANGE[0], seconds=15.0, seed=0).fell
