"""A 50 Hz model-based trot for the travdata quadruped: gait clock, foot placement, leg IK, joint PD.

It needs no training and no GPU. Every 20 ms `TrotController.step(data, command)` advances the gait phase,
places each foot from the command (stance feet slide backwards at the commanded body velocity, swing feet
land ahead by half a stride plus a Raibert correction), levels the trunk by expressing the foot targets in the
measured roll/pitch frame, solves the leg inverse kinematics, and sets the position servos' targets; then it
steps the physics 10 times (2 ms each). Stance legs get a gravity feed-forward torque
``-J^T (0, 0, m g / n_stance)`` and every joint a feed-forward that cancels the servo damping at the desired
joint velocity, both sent as an offset of the position target (``ctrl = q_des + tau_ff / kp``) so the servos
still clip at the motor torque limits.

Usage::

    model = mujoco.MjModel.from_xml_string(robot_mjcf())
    data = mujoco.MjData(model)
    ctrl = TrotController(model)
    ctrl.reset(data)
    for _ in range(250):                      # 5 s
        ctrl.step(data, (0.5, 0.0, 0.2))      # vx m/s, vy m/s, yaw rate rad/s; advances 20 ms
    ctrl.joint_targets, ctrl.gait_phase       # for LocomotionState and the critic input
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from travdata.errors import ConfigError
from travdata.sim import robot as R

COMMAND_LOW = np.array([-0.3, -0.3, -1.0])
"""Lower bounds of (vx m/s, vy m/s, yaw rate rad/s)."""
COMMAND_HIGH = np.array([0.8, 0.3, 1.0])
"""Upper bounds of (vx m/s, vy m/s, yaw rate rad/s)."""
LEG_PHASE_OFFSETS = np.array([0.0, 0.5, 0.5, 0.0])
"""Trot: FR and RL together, FL and RR half a cycle later (LEGS order)."""


@dataclass(frozen=True)
class TrotConfig:
    """Gait and feedback parameters of the trot (defaults measured to track within 0.1 m/s on flat ground)."""

    control_dt_s: float = 0.02
    """Control period (50 Hz); `step` advances physics by this much."""
    period_s: float = 0.4
    """Duration of one gait cycle."""
    duty: float = 0.6
    """Fraction of the cycle each foot is on the ground."""
    lift_m: float = 0.06
    """Swing foot apex height above the stance height."""
    height_m: float = R.STAND_HEIGHT_M
    """Commanded hip height above the feet."""
    raibert_gain: float = 0.15
    """Swing landing offset per m/s of velocity error (s)."""
    yaw_raibert_gain: float = 0.05
    """Swing landing rotation per rad/s of yaw-rate error (s)."""
    attitude_gain: float = 0.0
    """1 levels the trunk fully by counter-rotating the foot targets by the measured roll and pitch; 0 (the
    default, measured to track turns better) leaves levelling to the stiff stance servos."""
    gravity_feedforward: bool = True
    """Add the stance legs' share of the robot weight as joint torque feed-forward."""
    damping_feedforward: bool = True
    """Cancel the servo damping at the desired joint velocity."""
    lookahead: float = 0.5
    """Servo targets are taken this fraction of a control period ahead of the current phase."""
    integral_gain: float = 0.0
    """Integral action on the (vx, vy, yaw rate) tracking error (1/s); off by default (measured to destabilise
    fast turning trots)."""
    integral_limit: tuple[float, float, float] = (0.25, 0.25, 0.5)
    """Bound on the integral correction per command axis (m/s, m/s, rad/s)."""

    def __post_init__(self) -> None:
        if not 0.0 < self.duty < 1.0:
            raise ConfigError(f"TrotConfig.duty must be in (0, 1), got {self.duty}")
        if self.period_s <= 2 * self.control_dt_s:
            raise ConfigError(f"TrotConfig.period_s {self.period_s} too short for control_dt_s {self.control_dt_s}")


def clamp_command(command: Sequence[float]) -> np.ndarray:
    """The command (vx, vy, yaw rate) clipped to COMMAND_LOW..COMMAND_HIGH, float64 (3,)."""
    cmd = np.asarray(command, dtype=np.float64).reshape(-1)
    if cmd.shape != (3,):
        raise ConfigError(f"a locomotion command has 3 values (vx, vy, yaw rate), got shape {cmd.shape}")
    return np.clip(cmd, COMMAND_LOW, COMMAND_HIGH)


def leg_ik(foot_in_hip: np.ndarray, geometry: R.LegGeometry = R.GEOMETRY) -> np.ndarray:
    """Joint angles (..., 4, 3) = (hip, thigh, calf) putting each foot at `foot_in_hip` (..., 4, 3).

    Positions are relative to each leg's hip joint, in trunk-frame axes, legs in LEGS order. Unreachable
    targets are clamped to the nearest reachable point (fully stretched or folded) rather than raising, since
    gait targets near the edge are normal.
    """
    p = np.asarray(foot_in_hip, dtype=np.float64)
    side = np.array([R.LegGeometry.side(i) for i in range(4)])
    l1 = side * geometry.thigh_offset_m
    l2, l3 = geometry.thigh_length_m, geometry.calf_length_m
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    r2 = y * y + z * z
    leg_len = np.sqrt(np.maximum(r2 - l1 * l1, 1e-6))
    hip = np.arctan2(z, y) - np.arctan2(-leg_len, l1)
    hip = (hip + np.pi) % (2 * np.pi) - np.pi
    d2 = x * x + leg_len * leg_len
    cos_knee = np.clip((d2 - l2 * l2 - l3 * l3) / (2 * l2 * l3), -1.0, np.cos(0.9))
    knee = -np.arccos(cos_knee)
    beta = np.arctan2(-x, leg_len)
    thigh = beta - np.arctan2(l3 * np.sin(knee), l2 + l3 * np.cos(knee))
    return np.stack([hip, thigh, knee], axis=-1)


class TrotController:
    """The trot controller bound to one MuJoCo model of the travdata robot (alone or inside a scene)."""

    def __init__(self, model: mujoco.MjModel, config: TrotConfig | None = None) -> None:
        self.model = model
        self.config = config or TrotConfig()
        self._qpos_idx = R.joint_qpos_indices(model)
        self._dof_idx = R.joint_dof_indices(model)
        self._act_idx = R.actuator_indices(model)
        self._trunk = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, R.TRUNK_BODY)
        base = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "floating_base")
        self._base_qpos = int(model.jnt_qposadr[base])
        self._base_dof = int(model.jnt_dofadr[base])
        self._feet = np.array([mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, g) for g in R.FOOT_GEOMS])
        self._foot_bodies = np.asarray(model.geom_bodyid)[self._feet]
        self._kp = np.asarray(model.actuator_gainprm)[self._act_idx, 0].copy()
        self._kv = -np.asarray(model.actuator_biasprm)[self._act_idx, 2].copy()
        self._weight_n = float(np.asarray(model.body_subtreemass)[self._trunk]) * float(-model.opt.gravity[2])
        self._nsub = round(self.config.control_dt_s / model.opt.timestep)
        if self._nsub < 1 or abs(self._nsub * model.opt.timestep - self.config.control_dt_s) > 1e-9:
            raise ConfigError(
                f"control period {self.config.control_dt_s} s is not a multiple of the physics step "
                f"{model.opt.timestep} s; pick a timestep dividing it"
            )
        hips = np.stack([R.GEOMETRY.hip_position(i) for i in range(4)])
        side = np.array([R.LegGeometry.side(i) for i in range(4)])
        self._hips = hips
        self._neutral = hips + np.stack([np.zeros(4), side * R.GEOMETRY.thigh_offset_m, np.zeros(4)], axis=1)
        self._jac_p = np.zeros((3, model.nv))
        self._q_low = np.array([R.JOINT_RANGES_RAD[n.split("_")[1]][0] for n in R.JOINT_NAMES])
        self._q_high = np.array([R.JOINT_RANGES_RAD[n.split("_")[1]][1] for n in R.JOINT_NAMES])
        self._yaw_dirs = np.stack([-self._neutral[:, 1], self._neutral[:, 0]], axis=1)
        self.phase = 0.0
        self.command = np.zeros(3)
        self.joint_targets = R.DEFAULT_JOINT_POS.copy()
        self.in_stance = np.ones(4, dtype=bool)
        self._integral = np.zeros(3)

    @property
    def gait_phase(self) -> float:
        """The gait clock in [0, 1): 0 is the touchdown of the FR / RL pair."""
        return float(self.phase)

    @property
    def control_dt_s(self) -> float:
        """Seconds of simulated time one `step` advances."""
        return self._nsub * float(self.model.opt.timestep)

    def reset(self, data: mujoco.MjData, phase: float = 0.0) -> None:
        """Restart the gait clock and hold the standing pose (does not move the robot)."""
        self.phase = float(phase) % 1.0
        self.command = np.zeros(3)
        self.joint_targets = R.DEFAULT_JOINT_POS.copy()
        self._integral = np.zeros(3)
        data.ctrl[self._act_idx] = R.DEFAULT_JOINT_POS

    def step(self, data: mujoco.MjData, command: Sequence[float]) -> None:
        """Compute the servo targets for `command` (vx, vy, yaw rate; clamped) and advance physics 20 ms."""
        self.compute(data, command)
        mujoco.mj_step(self.model, data, nstep=self._nsub)
        self.advance_clock()

    def advance_clock(self) -> None:
        """Move the gait phase on by one control period; call it after stepping physics yourself."""
        self.phase = (self.phase + self.control_dt_s / self.config.period_s) % 1.0

    def compute(self, data: mujoco.MjData, command: Sequence[float]) -> np.ndarray:
        """Set and return ``data.ctrl`` for the 12 servos from the state and `command`, without stepping."""
        cfg = self.config
        cmd = clamp_command(command)
        self.command = cmd
        rot = data.xmat[self._trunk].reshape(3, 3)
        v_body = rot.T @ data.qvel[self._base_dof : self._base_dof + 3]
        w_body = data.qvel[self._base_dof + 3 : self._base_dof + 6]
        roll_pitch = _roll_pitch_matrix(rot, cfg.attitude_gain)
        measured = np.array([v_body[0], v_body[1], w_body[2]])
        limit = np.asarray(cfg.integral_limit)
        self._integral = np.clip(
            self._integral + cfg.integral_gain * self.control_dt_s * (cmd - measured), -limit, limit
        )
        cmd_eff = cmd + self._integral

        ahead = cfg.lookahead * self.control_dt_s / cfg.period_s
        step_phase = self.control_dt_s / cfg.period_s
        phases = np.array([self.phase + ahead, self.phase + ahead + step_phase])
        q, stance = self._targets(phases, cmd_eff, cmd, v_body, w_body, roll_pitch)
        qd_des = (q[1] - q[0]) / self.control_dt_s
        q_des = np.clip(q[0], self._q_low, self._q_high)
        stance = stance[0]
        self.joint_targets = q_des
        self.in_stance = stance

        tau_ff = np.zeros(12)
        if cfg.damping_feedforward:
            tau_ff += self._kv * qd_des
        if cfg.gravity_feedforward and stance.any():
            force = np.array([0.0, 0.0, self._weight_n / float(stance.sum())])
            for leg in np.flatnonzero(stance):
                mujoco.mj_jac(
                    self.model,
                    data,
                    self._jac_p,
                    None,
                    data.geom_xpos[self._feet[leg]],
                    int(self._foot_bodies[leg]),
                )
                cols = self._dof_idx[3 * leg : 3 * leg + 3]
                tau_ff[3 * leg : 3 * leg + 3] -= self._jac_p[:, cols].T @ force
        ctrl = q_des + tau_ff / self._kp
        data.ctrl[self._act_idx] = ctrl
        return ctrl

    def _targets(
        self,
        phases: np.ndarray,
        cmd: np.ndarray,
        cmd_ref: np.ndarray,
        v_body: np.ndarray,
        w_body: np.ndarray,
        roll_pitch: np.ndarray,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Joint targets (P, 12) and stance flags (P, 4) at each gait phase in `phases` (P,)."""
        cfg = self.config
        t_stance = cfg.duty * cfg.period_s
        leg_phase = (phases[:, None] + LEG_PHASE_OFFSETS) % 1.0
        stance = leg_phase < cfg.duty
        s = np.where(stance, leg_phase / cfg.duty, (leg_phase - cfg.duty) / (1.0 - cfg.duty))
        neutral = self._neutral[:, :2]
        # A world-fixed foot seen from a trunk moving at (vx, vy, w) travels an arc about the turn centre.
        w = float(cmd[2]) if abs(cmd[2]) > 1e-3 else 1e-3
        centre = np.array([-cmd[1] / w, cmd[0] / w])
        tau = np.where(stance, (s - 0.5) * t_stance, 0.0)
        xy_stance = centre + _rotate(neutral - centre, -w * tau)
        lift_off = centre + _rotate(neutral - centre, -w * 0.5 * t_stance)
        touch_down = centre + _rotate(neutral - centre, w * 0.5 * t_stance)
        err = v_body[:2] - cmd_ref[:2]
        yaw_err = w_body[2] - cmd_ref[2]
        land = touch_down + cfg.raibert_gain * err + cfg.yaw_raibert_gain * yaw_err * self._yaw_dirs
        smooth = s * s * (3.0 - 2.0 * s)
        xy_swing = lift_off + smooth[..., None] * (land - lift_off)
        xy = np.where(stance[..., None], xy_stance, xy_swing)
        z = np.where(stance, 0.0, cfg.lift_m * np.sin(np.pi * s)) - cfg.height_m
        feet_level = np.concatenate([xy, z[..., None]], axis=-1)
        feet_body = feet_level @ roll_pitch  # row-vector form of roll_pitch.T @ p
        q = leg_ik(feet_body - self._hips)
        return q.reshape(len(phases), 12), stance


def _rotate(xy: np.ndarray, angle: np.ndarray | float) -> np.ndarray:
    """Rotate 2-D points (..., 2) by `angle` (broadcast against (...)) rad about the origin."""
    c, s = np.cos(angle), np.sin(angle)
    x, y = xy[..., 0], xy[..., 1]
    return np.stack(np.broadcast_arrays(c * x - s * y, s * x + c * y), axis=-1)


def _roll_pitch_matrix(rot: np.ndarray, gain: float) -> np.ndarray:
    """The roll/pitch part of the trunk rotation (yaw removed), scaled by `gain` in angle."""
    yaw = np.arctan2(rot[1, 0], rot[0, 0])
    c, s = np.cos(yaw), np.sin(yaw)
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    rp = rz.T @ rot
    if gain == 1.0:
        return rp
    roll = np.arctan2(rp[2, 1], rp[2, 2]) * gain
    pitch = np.arcsin(np.clip(-rp[2, 0], -1.0, 1.0)) * gain
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return ry @ rx


__all__ = [
    "COMMAND_HIGH",
    "COMMAND_LOW",
    "LEG_PHASE_OFFSETS",
    "TrotConfig",
    "TrotController",
    "clamp_command",
    "leg_ik",
]
