"""The quadruped MJCF: mass, joints, actuators, sensors, camera mount, collision filtering, standing."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from travdata.sim import robot as R


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(R.robot_mjcf())


def test_mass_is_go1_sized(model: mujoco.MjModel) -> None:
    trunk = model.body(R.TRUNK_BODY).id
    assert 11.0 < model.body_subtreemass[trunk] < 13.5


def test_timestep_is_two_ms_or_finer(model: mujoco.MjModel) -> None:
    assert model.opt.timestep <= 0.002


def test_coarser_timestep_is_rejected() -> None:
    from travdata.errors import ConfigError

    with pytest.raises(ConfigError, match="coarser"):
        R.robot_mjcf(timestep_s=0.005)


def test_joints_are_hinges_in_legged_gym_order(model: mujoco.MjModel) -> None:
    hinge_names = [model.joint(i).name for i in range(model.njnt) if model.jnt_type[i] == mujoco.mjtJoint.mjJNT_HINGE]
    assert hinge_names == list(R.JOINT_NAMES)
    assert [n.split("_")[0] for n in R.JOINT_NAMES[::3]] == ["FR", "FL", "RR", "RL"]


def test_actuator_force_limits_match_motor_torques(model: mujoco.MjModel) -> None:
    ids = R.actuator_indices(model)
    assert list(model.actuator_trnid[ids, 0]) == [model.joint(n).id for n in R.JOINT_NAMES]
    np.testing.assert_allclose(model.actuator_forcerange[ids, 1], R.TORQUE_LIMITS_NM)
    np.testing.assert_allclose(model.actuator_forcerange[ids, 0], -R.TORQUE_LIMITS_NM)
    assert model.actuator_forcelimited[ids].all()


@pytest.mark.parametrize("name", ["imu_gyro", "imu_acc", "imu_quat"])
def test_imu_sensor_exists(model: mujoco.MjModel, name: str) -> None:
    assert model.sensor(name).id >= 0


def test_head_camera_looks_forward_and_down(model: mujoco.MjModel) -> None:
    data = mujoco.MjData(model)
    R.reset_to_stand(model, data)
    cam = model.camera(R.HEAD_CAMERA).id
    view = -data.cam_xmat[cam].reshape(3, 3)[:, 2]  # cameras look along their -z axis
    assert view[0] > 0.9 and -0.5 < view[2] < -0.1
    assert model.site(R.HEAD_CAMERA).id >= 0


def test_robot_geoms_are_named_and_do_not_self_collide(model: mujoco.MjModel) -> None:
    ids = R.robot_geom_ids(model)
    names = {model.geom(i).name for i in ids}
    assert set(R.FOOT_GEOMS) <= names
    assert all(n.startswith("robot_") for n in names - set(R.FOOT_GEOMS))
    assert "floor" not in names
    # contype 2 / conaffinity 1: robot-robot pairs never pass MuJoCo's filter.
    assert not np.any(model.geom_contype[ids] & model.geom_conaffinity[ids])


def test_floor_friction_wins_over_the_feet() -> None:
    model = mujoco.MjModel.from_xml_string(R.robot_mjcf(floor_friction=0.12))
    data = mujoco.MjData(model)
    R.reset_to_stand(model, data)
    for _ in range(200):
        mujoco.mj_step(model, data)
    feet = {model.geom(g).id for g in R.FOOT_GEOMS}
    mus = [
        data.contact.friction[i, 0] for i in range(data.ncon) if {data.contact.geom1[i], data.contact.geom2[i]} & feet
    ]
    assert mus and np.allclose(mus, 0.12)


def test_robot_stands_in_default_pose() -> None:
    model = mujoco.MjModel.from_xml_string(R.robot_mjcf())
    data = mujoco.MjData(model)
    R.reset_to_stand(model, data)
    for _ in range(1000):  # 2 s holding the standing pose
        mujoco.mj_step(model, data)
    assert 0.27 < data.qpos[2] < 0.33
    np.testing.assert_allclose(data.qpos[R.joint_qpos_indices(model)], R.DEFAULT_JOINT_POS, atol=0.1)


def test_extra_world_geoms_collide_with_the_robot() -> None:
    box = '<geom name="wall" type="box" size="0.05 1 0.3" pos="0.3 0 0.3"/>'
    model = mujoco.MjModel.from_xml_string(R.robot_mjcf(extra_worldbody=box))
    data = mujoco.MjData(model)
    R.reset_to_stand(model, data)
    data.qpos[0] = 0.1  # trunk front face at x = 0.288, past the wall's face at x = 0.25
    mujoco.mj_forward(model, data)
    wall = model.geom("wall").id
    robot = set(R.robot_geom_ids(model).tolist())
    pairs = [(data.contact.geom1[i], data.contact.geom2[i]) for i in range(data.ncon)]
    assert any(wall in p and (set(p) & robot) for p in pairs)
