"""The Go1-sized quadruped as MJCF text: primitive geoms, ~12.4 kg, 12 torque-limited position-servo joints.

The model is written for travdata (dimensions after the public Unitree Go1 datasheet, not copied from any
model file). Joints follow the legged_gym / Unitree order FR, FL, RR, RL x (hip, thigh, calf). Each joint is
driven by a MuJoCo ``position`` actuator whose force is clipped to the motor's torque limit; the controller
adds feed-forward torque by offsetting the position target (see `travdata.sim.controller`).

Two ways to use it:

* `robot_mjcf()` gives a complete model of the robot on a flat plane (optionally with your own world geoms);
* `robot_parts()` gives the pieces (defaults, assets, body, actuators, sensors) to assemble a scene by hand.

Collision filtering: robot geoms have ``contype=2 conaffinity=1``, so they never collide with each other but
do collide with any world geom left at MuJoCo's defaults (``contype=1 conaffinity=1``). All robot geom names
start with ``robot_`` except the four feet, named ``<leg>_foot``; `robot_geom_ids` lists them all.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from travdata.errors import ConfigError

LEGS = ("FR", "FL", "RR", "RL")
"""Leg prefixes in legged_gym / Unitree order."""
JOINT_NAMES = tuple(f"{leg}_{part}_joint" for leg in LEGS for part in ("hip", "thigh", "calf"))
"""The 12 actuated hinge joints, in the order every travdata array uses."""
FOOT_GEOMS = tuple(f"{leg}_foot" for leg in LEGS)
"""Names of the four spherical foot geoms."""

DEFAULT_JOINT_POS = np.array([-0.1, 0.8, -1.5, 0.1, 0.8, -1.5, -0.1, 1.0, -1.5, 0.1, 1.0, -1.5], dtype=np.float64)
"""Standing pose in rad, JOINT_NAMES order (legged_gym's Go1 defaults)."""
DEFAULT_JOINT_POS.setflags(write=False)

TORQUE_LIMITS_NM = np.array([23.7, 23.7, 35.55] * 4, dtype=np.float64)
"""Motor torque limits in N m (Go1: hip and thigh 23.7, calf 35.55), JOINT_NAMES order."""
TORQUE_LIMITS_NM.setflags(write=False)

JOINT_RANGES_RAD = {"hip": (-0.863, 0.863), "thigh": (-0.686, 4.501), "calf": (-2.818, -0.888)}
"""Mechanical joint limits in rad."""

TIMESTEP_S = 0.002
"""Physics step in seconds (the issue asks for 2 ms or finer)."""
TRUNK_BODY = "trunk"
"""Name of the floating base body; its free joint is called ``floating_base``."""
HEAD_CAMERA = "head_camera"
"""Name of the forward-looking camera (and of its mount site) on the head, pitched 15 degrees down."""
IMU_SITE = "imu"
"""Site at the trunk centre carrying the IMU sensors ``imu_gyro``, ``imu_acc`` and ``imu_quat``."""
STAND_HEIGHT_M = 0.30
"""Nominal trunk height above the ground while trotting (m)."""
SPAWN_HEIGHT_M = 0.33
"""Trunk height at which `robot_mjcf` places the robot (m); it settles onto its feet."""


@dataclass(frozen=True)
class LegGeometry:
    """Kinematic dimensions shared by the MJCF and the controller's inverse kinematics (metres)."""

    hip_x_m: float = 0.1881
    """Forward offset of the front hip joints from the trunk centre (rear hips at minus this)."""
    hip_y_m: float = 0.04675
    """Lateral offset of the left hip joints (right hips at minus this)."""
    thigh_offset_m: float = 0.08
    """Lateral offset from the hip joint to the thigh joint (outwards)."""
    thigh_length_m: float = 0.213
    calf_length_m: float = 0.213
    foot_radius_m: float = 0.02

    def hip_position(self, leg: int) -> np.ndarray:
        """Hip joint position of leg index `leg` (LEGS order) in the trunk frame, (3,)."""
        sx = 1.0 if LEGS[leg][0] == "F" else -1.0
        return np.array([sx * self.hip_x_m, self.side(leg) * self.hip_y_m, 0.0])

    @staticmethod
    def side(leg: int) -> float:
        """+1 for left legs, -1 for right legs."""
        return 1.0 if LEGS[leg][1] == "L" else -1.0


GEOMETRY = LegGeometry()
"""The robot's leg geometry."""

MASSES_KG = {"trunk": 5.2, "hip": 0.6, "thigh": 1.0, "calf": 0.2}
"""Link masses; total 5.2 + 4 * 1.8 = 12.4 kg."""


@dataclass(frozen=True)
class RobotParts:
    """MJCF fragments for assembling the robot into a scene.

    Put `default` inside ``<default>``, `asset` inside ``<asset>``, `body` inside ``<worldbody>``, `actuator`
    inside ``<actuator>`` and `sensor` inside ``<sensor>``. `option` is a complete ``<option>`` element.
    """

    option: str
    default: str
    asset: str
    body: str
    actuator: str
    sensor: str


def _f(values: tuple[float, ...] | list[float] | np.ndarray) -> str:
    return " ".join(f"{v:.6g}" for v in values)


def _leg_body(leg: int, geo: LegGeometry) -> str:
    name = LEGS[leg]
    side = geo.side(leg)
    hip = geo.hip_position(leg)
    lo_h, hi_h = JOINT_RANGES_RAD["hip"]
    lo_t, hi_t = JOINT_RANGES_RAD["thigh"]
    lo_c, hi_c = JOINT_RANGES_RAD["calf"]
    half_t = geo.thigh_length_m / 2.0
    half_c = geo.calf_length_m / 2.0
    return f"""
      <body name="{name}_hip" pos="{_f(hip)}">
        <inertial pos="0 {side * 0.01:.4f} 0" mass="{MASSES_KG["hip"]}" diaginertia="0.0006 0.0008 0.0006"/>
        <joint name="{name}_hip_joint" class="robot_hip" axis="1 0 0" range="{lo_h} {hi_h}"/>
        <geom name="robot_{name}_hip" class="robot_col" type="cylinder" size="0.046 0.02"
              pos="0 {side * 0.045:.4f} 0" quat="0.7071068 0.7071068 0 0" rgba="0.25 0.25 0.28 1"/>
        <body name="{name}_thigh" pos="0 {side * geo.thigh_offset_m:.4f} 0">
          <inertial pos="0 0 {-0.03:.3f}" mass="{MASSES_KG["thigh"]}" diaginertia="0.0055 0.0055 0.0009"/>
          <joint name="{name}_thigh_joint" class="robot_thigh" axis="0 1 0" range="{lo_t} {hi_t}"/>
          <geom name="robot_{name}_thigh" class="robot_col" type="box" size="0.0165 0.0122 {half_t:.4f}"
                pos="0 0 {-half_t:.4f}" rgba="0.75 0.75 0.78 1"/>
          <body name="{name}_calf" pos="0 0 {-geo.thigh_length_m:.4f}">
            <inertial pos="0 0 {-half_c:.4f}" mass="{MASSES_KG["calf"]}" diaginertia="0.0012 0.0012 0.00005"/>
            <joint name="{name}_calf_joint" class="robot_calf" axis="0 1 0" range="{lo_c} {hi_c}"/>
            <geom name="robot_{name}_calf" class="robot_col" type="capsule" size="0.011"
                  fromto="0 0 -0.02 0 0 {-(geo.calf_length_m - 0.03):.4f}" rgba="0.2 0.2 0.22 1"/>
            <geom name="{name}_foot" class="robot_foot" type="sphere" size="{geo.foot_radius_m}"
                  pos="0 0 {-geo.calf_length_m:.4f}"/>
          </body>
        </body>
      </body>"""


def robot_parts(
    geometry: LegGeometry = GEOMETRY,
    *,
    kp: float = 120.0,
    kv: float = 6.0,
    spawn_pos: tuple[float, float, float] = (0.0, 0.0, SPAWN_HEIGHT_M),
    spawn_yaw_rad: float = 0.0,
    timestep_s: float = TIMESTEP_S,
) -> RobotParts:
    """MJCF fragments of the robot; `kp` (N m/rad) and `kv` (N m s/rad) are the joint servo gains."""
    if timestep_s > TIMESTEP_S:
        raise ConfigError(f"robot timestep {timestep_s} s is coarser than {TIMESTEP_S} s; use 0.002 or finer")
    half = spawn_yaw_rad / 2.0
    quat = (np.cos(half), 0.0, 0.0, np.sin(half))
    option = (
        f'<option timestep="{timestep_s}" integrator="implicitfast" cone="pyramidal">'
        '<flag warmstart="enable"/></option>'
    )
    default = f"""
    <default class="robot">
      <joint damping="0.05" armature="0.01" frictionloss="0.05" limited="true"/>
      <geom contype="2" conaffinity="1" condim="3" friction="0.8 0.02 0.01"/>
      <position kp="{kp}" kv="{kv}" forcelimited="true" ctrllimited="false"/>
      <default class="robot_col"><geom group="1" density="0" contype="2" conaffinity="1"/></default>
      <default class="robot_foot">
        <geom group="1" density="0" condim="3" priority="0" friction="0.8 0.02 0.01"
              solref="0.005 1" rgba="0.1 0.1 0.1 1"/>
      </default>
      <default class="robot_hip">
        <position forcerange="-{TORQUE_LIMITS_NM[0]} {TORQUE_LIMITS_NM[0]}"/>
      </default>
      <default class="robot_thigh">
        <position forcerange="-{TORQUE_LIMITS_NM[1]} {TORQUE_LIMITS_NM[1]}"/>
      </default>
      <default class="robot_calf">
        <position forcerange="-{TORQUE_LIMITS_NM[2]} {TORQUE_LIMITS_NM[2]}"/>
      </default>
    </default>"""
    legs = "".join(_leg_body(i, geometry) for i in range(4))
    cam_pitch = np.deg2rad(15.0)
    s, c = np.sin(cam_pitch), np.cos(cam_pitch)
    body = f"""
    <body name="{TRUNK_BODY}" childclass="robot" pos="{_f(spawn_pos)}" quat="{_f(quat)}">
      <freejoint name="floating_base"/>
      <inertial pos="0 0 0" mass="{MASSES_KG["trunk"]}" diaginertia="0.016 0.06 0.068"/>
      <geom name="robot_trunk" class="robot_col" type="box" size="0.188 0.0468 0.057" rgba="0.8 0.8 0.82 1"/>
      <geom name="robot_head" class="robot_col" type="box" size="0.02 0.04 0.03" pos="0.205 0 0.01"
            rgba="0.15 0.15 0.15 1"/>
      <site name="{IMU_SITE}" pos="0 0 0" size="0.01"/>
      <site name="{HEAD_CAMERA}" pos="0.228 0 0.02" size="0.005"/>
      <camera name="{HEAD_CAMERA}" pos="0.228 0 0.02" xyaxes="0 -1 0 {s:.6f} 0 {c:.6f}" fovy="58"/>
      {legs}
    </body>"""
    actuator = "".join(
        f'\n    <position name="{j.removesuffix("_joint")}" joint="{j}" class="robot_{j.split("_")[1]}"/>'
        for j in JOINT_NAMES
    )
    sensor = f"""
    <gyro name="imu_gyro" site="{IMU_SITE}"/>
    <accelerometer name="imu_acc" site="{IMU_SITE}"/>
    <framequat name="imu_quat" objtype="site" objname="{IMU_SITE}"/>"""
    asset = """
    <texture name="robot_grid" type="2d" builtin="checker" width="256" height="256"
             rgb1="0.35 0.55 0.3" rgb2="0.3 0.5 0.27"/>
    <material name="robot_floor" texture="robot_grid" texrepeat="8 8" reflectance="0"/>"""
    return RobotParts(option=option, default=default, asset=asset, body=body, actuator=actuator, sensor=sensor)


def robot_mjcf(
    *,
    floor_friction: float = 1.0,
    with_floor: bool = True,
    extra_worldbody: str = "",
    extra_asset: str = "",
    kp: float = 120.0,
    kv: float = 6.0,
    spawn_pos: tuple[float, float, float] = (0.0, 0.0, SPAWN_HEIGHT_M),
    spawn_yaw_rad: float = 0.0,
    timestep_s: float = TIMESTEP_S,
) -> str:
    """A complete ``<mujoco>`` model: the robot standing on a flat plane of sliding friction `floor_friction`.

    The floor has contact ``priority="1"`` (above the feet's 0), so its friction is the one MuJoCo uses, as
    the issue requires of terrain patches. `extra_worldbody` / `extra_asset` are spliced in verbatim (world
    geoms for a scene); set `with_floor=False` when they bring their own ground.
    """
    parts = robot_parts(kp=kp, kv=kv, spawn_pos=spawn_pos, spawn_yaw_rad=spawn_yaw_rad, timestep_s=timestep_s)
    floor = (
        f'<geom name="floor" type="plane" size="50 50 0.1" material="robot_floor" priority="1" '
        f'friction="{floor_friction:.6g} 0.02 0.01" condim="3"/>'
        if with_floor
        else ""
    )
    return f"""<mujoco model="travdata_go1">
  <compiler angle="radian" autolimits="true"/>
  {parts.option}
  <visual><global offwidth="640" offheight="480"/><quality shadowsize="0"/></visual>
  <default>{parts.default}
  </default>
  <asset>{parts.asset}{extra_asset}
  </asset>
  <worldbody>
    <light name="sun" pos="0 0 5" dir="0 0 -1" directional="true" castshadow="false"/>
    {floor}
    {extra_worldbody}
    {parts.body}
  </worldbody>
  <actuator>{parts.actuator}
  </actuator>
  <sensor>{parts.sensor}
  </sensor>
</mujoco>
"""


def robot_geom_ids(model: object) -> np.ndarray:
    """Ids of every geom on the robot (trunk subtree), for telling robot contacts from world contacts."""
    trunk = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, TRUNK_BODY)
    root = np.asarray(model.body_rootid)
    return np.flatnonzero(root[np.asarray(model.geom_bodyid)] == root[trunk])


def reset_to_stand(
    model: object,
    data: object,
    *,
    xy: tuple[float, float] = (0.0, 0.0),
    yaw_rad: float = 0.0,
    height_m: float = SPAWN_HEIGHT_M,
) -> None:
    """Put the robot at `xy`, heading `yaw_rad`, in the standing pose at rest, and run forward kinematics."""
    mujoco.mj_resetData(model, data)
    jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "floating_base")
    adr = int(model.jnt_qposadr[jid])
    data.qpos[adr : adr + 3] = (xy[0], xy[1], height_m)
    data.qpos[adr + 3 : adr + 7] = (np.cos(yaw_rad / 2.0), 0.0, 0.0, np.sin(yaw_rad / 2.0))
    data.qpos[joint_qpos_indices(model)] = DEFAULT_JOINT_POS
    data.ctrl[actuator_indices(model)] = DEFAULT_JOINT_POS
    mujoco.mj_forward(model, data)


def joint_qpos_indices(model: object) -> np.ndarray:
    """qpos addresses of the 12 joints, JOINT_NAMES order."""
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in JOINT_NAMES]
    return np.asarray(model.jnt_qposadr)[ids].astype(np.int64)


def joint_dof_indices(model: object) -> np.ndarray:
    """qvel / dof addresses of the 12 joints, JOINT_NAMES order."""
    ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, n) for n in JOINT_NAMES]
    return np.asarray(model.jnt_dofadr)[ids].astype(np.int64)


def actuator_indices(model: object) -> np.ndarray:
    """Actuator ids of the 12 joint servos, JOINT_NAMES order."""
    return np.array(
        [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n.removesuffix("_joint")) for n in JOINT_NAMES],
        dtype=np.int64,
    )


__all__ = [
    "DEFAULT_JOINT_POS",
    "FOOT_GEOMS",
    "GEOMETRY",
    "HEAD_CAMERA",
    "IMU_SITE",
    "JOINT_NAMES",
    "JOINT_RANGES_RAD",
    "LEGS",
    "MASSES_KG",
    "SPAWN_HEIGHT_M",
    "STAND_HEIGHT_M",
    "TIMESTEP_S",
    "TORQUE_LIMITS_NM",
    "TRUNK_BODY",
    "LegGeometry",
    "RobotParts",
    "actuator_indices",
    "joint_dof_indices",
    "joint_qpos_indices",
    "reset_to_stand",
    "robot_geom_ids",
    "robot_mjcf",
    "robot_parts",
]
