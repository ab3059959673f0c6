"""The simulated robot's proprioception as dataset feature columns, and the critic input built from them.

The simulator and a recorded log must give the critic the same numbers, so the simulator does not assemble the
47-value vector itself: it writes the same feature columns a converted log has (names from
`travdata.io.features`) and `travdata.io.critic_obs.CriticInputSpec.build` turns either into critic inputs.
Also here: foot contacts and the friction under the feet, which the reward and the ground truth need.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import mujoco
import numpy as np

from travdata.io import features as F
from travdata.io.critic_obs import CriticInputSpec, default_critic_spec
from travdata.sim import robot as R

CRITIC_FEATURES = (
    F.IMU_ANGULAR_VELOCITY,
    F.IMU_ORIENTATION,
    F.ACTION,
    F.JOINT_POSITION,
    F.JOINT_VELOCITY,
    F.LOCO_JOINT_TARGETS,
    F.LOCO_GAIT_PHASE,
)
"""The feature columns `state_features` fills, which are the ones the default critic spec reads."""


def default_spec() -> CriticInputSpec:
    """The 47-value legged_gym-ordered critic input for this robot's standing pose."""
    return default_critic_spec(R.DEFAULT_JOINT_POS)


class RobotState:
    """Reads the robot's proprioception and contacts out of any MuJoCo model containing the travdata robot."""

    def __init__(self, model: mujoco.MjModel) -> None:
        self.model = model
        self.trunk = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, R.TRUNK_BODY)
        base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "floating_base")
        self.base_qpos = int(model.jnt_qposadr[base])
        self.base_dof = int(model.jnt_dofadr[base])
        self.qpos_idx = R.joint_qpos_indices(model)
        self.dof_idx = R.joint_dof_indices(model)
        self.feet = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in R.FOOT_GEOMS])
        self.robot_geoms = R.robot_geom_ids(model)

    def quat_xyzw(self, data: mujoco.MjData) -> np.ndarray:
        """Trunk orientation quaternion (x, y, z, w), (4,)."""
        w, x, y, z = data.xquat[self.trunk]
        return np.array([x, y, z, w])

    def body_velocity(self, data: mujoco.MjData) -> np.ndarray:
        """Trunk linear velocity in the body frame, m/s, (3,)."""
        rot = data.xmat[self.trunk].reshape(3, 3)
        return rot.T @ data.qvel[self.base_dof : self.base_dof + 3]

    def body_angular_velocity(self, data: mujoco.MjData) -> np.ndarray:
        """Trunk angular velocity in the body frame, rad/s, (3,) (MuJoCo's free joint already uses it)."""
        return np.array(data.qvel[self.base_dof + 3 : self.base_dof + 6])

    def projected_gravity(self, data: mujoco.MjData) -> np.ndarray:
        """Unit gravity direction in the body frame, (3,)."""
        rot = data.xmat[self.trunk].reshape(3, 3)
        return rot.T @ np.array([0.0, 0.0, -1.0])

    def joint_position(self, data: mujoco.MjData) -> np.ndarray:
        """Joint angles, rad, JOINT_NAMES order, (12,)."""
        return np.array(data.qpos[self.qpos_idx])

    def joint_velocity(self, data: mujoco.MjData) -> np.ndarray:
        """Joint velocities, rad/s, JOINT_NAMES order, (12,)."""
        return np.array(data.qvel[self.dof_idx])

    def foot_contacts(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """(in_contact (4,) bool, friction (4,) float) per foot against the world; friction is NaN off ground.

        The friction is the one MuJoCo actually uses for the contact (after priority / max mixing).
        """
        touching = np.zeros(4, dtype=bool)
        friction = np.full(4, np.nan)
        ncon = data.ncon
        if ncon == 0:
            return touching, friction
        geom1 = data.contact.geom1[:ncon]
        geom2 = data.contact.geom2[:ncon]
        mu = data.contact.friction[:ncon, 0]
        for leg, foot in enumerate(self.feet):
            hit = ((geom1 == foot) & ~np.isin(geom2, self.robot_geoms)) | (
                (geom2 == foot) & ~np.isin(geom1, self.robot_geoms)
            )
            if hit.any():
                touching[leg] = True
                friction[leg] = float(mu[hit].min())
        return touching, friction

    def foot_velocity_xy(self, data: mujoco.MjData) -> np.ndarray:
        """Horizontal world-frame velocity (4, 2) of each foot sphere's centre, m/s (slip when in contact)."""
        out = np.empty((4, 2))
        vel = np.zeros(6)
        for leg, foot in enumerate(self.feet):
            mujoco.mj_objectVelocity(self.model, data, mujoco.mjtObj.mjOBJ_GEOM, int(foot), vel, 0)
            out[leg] = vel[3:5]
        return out

    def state_features(
        self, data: mujoco.MjData, command: Sequence[float], joint_targets: np.ndarray, gait_phase: float
    ) -> dict[str, np.ndarray]:
        """One frame of the critic's feature columns, each shaped (1, ...), from the simulator state.

        `joint_targets` and `gait_phase` are the controller's last targets and current phase, i.e. what a
        log's LocomotionState message carries at this instant.
        """
        return {
            F.IMU_ANGULAR_VELOCITY: self.body_angular_velocity(data)[None],
            F.IMU_ORIENTATION: self.quat_xyzw(data)[None],
            F.ACTION: np.asarray(command, dtype=np.float64).reshape(1, 3),
            F.JOINT_POSITION: self.joint_position(data)[None],
            F.JOINT_VELOCITY: self.joint_velocity(data)[None],
            F.LOCO_JOINT_TARGETS: np.asarray(joint_targets, dtype=np.float64).reshape(1, -1),
            F.LOCO_GAIT_PHASE: np.array([[float(gait_phase)]]),
        }


def stack_features(frames: Sequence[Mapping[str, np.ndarray]]) -> dict[str, np.ndarray]:
    """Concatenate per-frame feature columns (as from `RobotState.state_features`) into (N, ...) columns."""
    if not frames:
        return {name: np.zeros((0,)) for name in CRITIC_FEATURES}
    return {name: np.concatenate([f[name] for f in frames], axis=0) for name in frames[0]}


def critic_input_from_sim(
    state: RobotState,
    data: mujoco.MjData,
    command: Sequence[float],
    joint_targets: np.ndarray,
    gait_phase: float,
    spec: CriticInputSpec | None = None,
) -> np.ndarray:
    """The critic input (47,) float32 for the current simulator state, via the same spec a log would use."""
    columns = state.state_features(data, command, joint_targets, gait_phase)
    return (spec or default_spec()).build(columns)[0]


__all__ = ["CRITIC_FEATURES", "RobotState", "critic_input_from_sim", "default_spec", "stack_features"]
