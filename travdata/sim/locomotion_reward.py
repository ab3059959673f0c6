"""The locomotion reward whose value function is the critic V^c: the paper's terms, legged_gym-style weights.

Terms (paper, Sec. IV-A): command tracking (planar velocity and yaw rate, Gaussian kernels), following the
gait reference (feet on the ground exactly when the gait clock says stance), base orientation (tilt), vertical
base velocity, base shaking (roll and pitch rates), foot slip (feet sliding while they bear weight, the
legged_gym ``feet_slip`` idea), joint velocity and joint acceleration. Slip and shaking are what low-friction
ground does to a trot, so their weights decide how much the critic's return drops on pools. As in legged_gym
every weight is multiplied by the control period, so a return does not depend on the control rate. Arrays may
carry any leading batch shape.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

TERMS = (
    "tracking_lin_vel",
    "tracking_ang_vel",
    "gait_reference",
    "orientation",
    "lin_vel_z",
    "ang_vel_xy",
    "foot_slip",
    "joint_vel",
    "joint_acc",
)
"""Names of the reward terms, in the order `LocomotionRewardConfig` weights them."""


@dataclass(frozen=True)
class LocomotionRewardConfig:
    """Weights (per second; multiplied by `dt_s`) and kernel widths of the locomotion reward."""

    tracking_lin_vel: float = 1.0
    """exp(-|v_xy - cmd_xy|^2 / tracking_sigma)."""
    tracking_ang_vel: float = 0.5
    """exp(-(w_z - cmd_yaw)^2 / tracking_sigma)."""
    gait_reference: float = 0.3
    """Fraction of feet whose contact matches the gait clock's stance/swing schedule."""
    orientation: float = -10.0
    """|projected gravity_xy|^2 (trunk tilt); weighted up from legged_gym's so slipping registers."""
    lin_vel_z: float = -2.0
    """v_z^2 in (m/s)^2."""
    ang_vel_xy: float = -0.5
    """|w_xy|^2 in (rad/s)^2 (roll and pitch rates: base shaking, the paper's "stabilising the base")."""
    foot_slip: float = -1.0
    """Sum over feet in contact of |v_foot_xy|^2 in (m/s)^2."""
    joint_vel: float = -1e-4
    """|qdot|^2 in (rad/s)^2, summed over the 12 joints."""
    joint_acc: float = -2.5e-7
    """|qddot|^2 in (rad/s^2)^2, summed over the 12 joints."""
    tracking_sigma: float = 0.25
    """Width of the tracking kernels."""
    dt_s: float = 0.02
    """Control period the weights are multiplied by."""

    def weights(self) -> dict[str, float]:
        """Term name -> weight already multiplied by dt_s."""
        values = asdict(self)
        return {name: float(values[name]) * self.dt_s for name in TERMS}


def reward_terms(
    *,
    velocity: np.ndarray,
    angular_velocity: np.ndarray,
    projected_gravity: np.ndarray,
    command: np.ndarray,
    joint_velocity: np.ndarray,
    joint_acceleration: np.ndarray,
    contact: np.ndarray,
    scheduled_stance: np.ndarray,
    foot_velocity: np.ndarray,
    config: LocomotionRewardConfig | None = None,
) -> dict[str, np.ndarray]:
    """Each term's unweighted value, shape (...,), from body-frame quantities.

    velocity: (..., 3) body-frame linear velocity m/s; angular_velocity: (..., 3) body-frame rad/s;
    projected_gravity: (..., 3) unit gravity in the body frame; command: (..., 3) (vx, vy, yaw rate);
    joint_velocity, joint_acceleration: (..., 12); contact, scheduled_stance: (..., 4) booleans per foot;
    foot_velocity: (..., 4, 2) horizontal world-frame foot velocities m/s.
    """
    cfg = config or LocomotionRewardConfig()
    v = np.asarray(velocity, dtype=np.float64)
    w = np.asarray(angular_velocity, dtype=np.float64)
    cmd = np.asarray(command, dtype=np.float64)
    g = np.asarray(projected_gravity, dtype=np.float64)
    lin_err = np.sum((v[..., :2] - cmd[..., :2]) ** 2, axis=-1)
    yaw_err = (w[..., 2] - cmd[..., 2]) ** 2
    touching = np.asarray(contact, dtype=bool)
    match = touching == np.asarray(scheduled_stance, dtype=bool)
    foot_speed2 = np.sum(np.asarray(foot_velocity, dtype=np.float64) ** 2, axis=-1)
    return {
        "tracking_lin_vel": np.exp(-lin_err / cfg.tracking_sigma),
        "tracking_ang_vel": np.exp(-yaw_err / cfg.tracking_sigma),
        "gait_reference": match.mean(axis=-1),
        "orientation": np.sum(g[..., :2] ** 2, axis=-1),
        "lin_vel_z": v[..., 2] ** 2,
        "ang_vel_xy": np.sum(w[..., :2] ** 2, axis=-1),
        "foot_slip": np.sum(np.where(touching, foot_speed2, 0.0), axis=-1),
        "joint_vel": np.sum(np.asarray(joint_velocity, dtype=np.float64) ** 2, axis=-1),
        "joint_acc": np.sum(np.asarray(joint_acceleration, dtype=np.float64) ** 2, axis=-1),
    }


def total_reward(terms: dict[str, np.ndarray], config: LocomotionRewardConfig | None = None) -> np.ndarray:
    """The weighted sum of `terms` (as from `reward_terms`), shape (...,)."""
    weights = (config or LocomotionRewardConfig()).weights()
    return sum(weights[name] * np.asarray(terms[name]) for name in TERMS)


__all__ = ["TERMS", "LocomotionRewardConfig", "reward_terms", "total_reward"]
