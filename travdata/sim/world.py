"""The robot in a scene: stepping physics and the trot controller, the head camera, goals and ground truth.

`World` owns one MuJoCo model (LOCO's robot from `travdata.sim.robot` spliced with a `SceneSpec`'s MJCF),
the `TrotController`, an optional `RGBDCamera`, and the ground-truth bookkeeping the benchmarks need:
seconds on pool ground, robot-obstacle collisions, goal arrivals, path length and time. One call of
`World.step(command)` advances one control period (20 ms); the planner environment and the recorder build
on it.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from travdata.errors import ConfigError
from travdata.sim.camera import DEFAULT_CAMERA, CameraConfig, RGBDCamera, RGBDFrame
from travdata.sim.scene_mjcf import scene_mjcf_parts
from travdata.sim.scene_spec import SceneSpec

os.environ.setdefault("MUJOCO_GL", "osmesa")

import mujoco

from travdata.sim import robot as R
from travdata.sim.controller import TrotConfig, TrotController

FALL_HEIGHT_M = 0.15
"""The robot counts as fallen when its trunk centre drops below this height..."""
FALL_UPRIGHT = 0.5
"""...or when the z component of its trunk's up axis drops below this."""
SETTLE_S = 0.2
"""Standing still this long after a reset lets the robot land from its spawn height."""


@dataclass(frozen=True)
class StepTruth:
    """Ground truth after one control period (20 ms), in the world (= odom) frame."""

    time_s: float
    xy: tuple[float, float]
    yaw_rad: float
    friction: float
    """Mean sliding friction of the ground under the four feet."""
    on_pool: bool
    """The trunk's ground projection lies on a pool."""
    collided: bool
    """The robot touched an obstacle during this period."""
    arrived: bool
    """The active goal was reached during this period (the next one is then active)."""
    goals_reached: int
    goal_index: int
    """Index of the goal active after this period; equals len(goals) once all are reached."""
    path_length_m: float
    pool_time_s: float
    collision_time_s: float
    collision_count: int
    """Number of separate contact episodes with obstacles since reset."""
    fallen: bool

    def to_info(self) -> dict[str, object]:
        """Plain-value dict for Gymnasium's `info`."""
        return {
            "time_s": self.time_s,
            "xy": np.array(self.xy),
            "yaw_rad": self.yaw_rad,
            "friction": self.friction,
            "on_pool": self.on_pool,
            "collided": self.collided,
            "arrived": self.arrived,
            "goals_reached": self.goals_reached,
            "goal_index": self.goal_index,
            "path_length_m": self.path_length_m,
            "pool_time_s": self.pool_time_s,
            "collision_time_s": self.collision_time_s,
            "collision_count": self.collision_count,
            "fallen": self.fallen,
        }


class GroundMap:
    """Vectorised pool lookup: friction and pool membership of many points at once (fast per-step truth)."""

    def __init__(self, scene: SceneSpec) -> None:
        pools = scene.pools
        self.grass_friction = scene.grass_friction
        self.centre = np.array([(p.x, p.y) for p in pools], dtype=float).reshape(-1, 2)
        self.cos = np.array([math.cos(p.yaw) for p in pools])
        self.sin = np.array([math.sin(p.yaw) for p in pools])
        self.disk = np.array([p.shape == "disk" for p in pools], dtype=bool)
        self.half = np.array([(p.size[0], p.size[-1]) for p in pools], dtype=float).reshape(-1, 2)
        self.friction = np.array([p.friction for p in pools], dtype=float)

    def inside(self, xy: np.ndarray) -> np.ndarray:
        """(N, P) mask: point n lies in pool p (same rule as `Pool.contains` with no margin)."""
        d = np.atleast_2d(xy)[:, None, :] - self.centre[None]
        lx = self.cos * d[..., 0] + self.sin * d[..., 1]
        ly = -self.sin * d[..., 0] + self.cos * d[..., 1]
        in_rect = (np.abs(lx) <= self.half[:, 0]) & (np.abs(ly) <= self.half[:, 1])
        in_disk = lx * lx + ly * ly <= self.half[:, 0] ** 2
        return np.where(self.disk, in_disk, in_rect)

    def friction_on_pool(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(friction (N,), on_pool (N,)) at points `xy` (N, 2); the last pool containing a point wins."""
        mask = self.inside(xy)
        on = mask.any(axis=1)
        if not len(self.friction):
            return np.full(len(mask), self.grass_friction), on
        last = mask.shape[1] - 1 - np.argmax(mask[:, ::-1], axis=1)
        return np.where(on, self.friction[last], self.grass_friction), on


def build_model(scene: SceneSpec, *, timestep_s: float = R.TIMESTEP_S) -> mujoco.MjModel:
    """Compile the travdata robot standing at `scene.start` inside `scene`."""
    parts = scene_mjcf_parts(scene)
    x, y, yaw = scene.start
    xml = R.robot_mjcf(
        with_floor=False,
        extra_worldbody=parts.worldbody,
        extra_asset=parts.asset,
        spawn_pos=(x, y, R.SPAWN_HEIGHT_M),
        spawn_yaw_rad=yaw,
        timestep_s=timestep_s,
    )
    return mujoco.MjModel.from_xml_string(xml)


class World:
    """The robot walking in a scene, with goals switching one after another and ground truth accumulated.

    `camera=None` skips the camera (physics-only runs). Call `reset()` before the first `step`.
    """

    def __init__(
        self,
        scene: SceneSpec,
        camera: CameraConfig | None = DEFAULT_CAMERA,
        trot: TrotConfig | None = None,
    ) -> None:
        self.scene = scene
        self.model = build_model(scene)
        self.data = mujoco.MjData(self.model)
        self.controller = TrotController(self.model, trot)
        self.camera = RGBDCamera(self.model, camera, exclude_body=R.TRUNK_BODY) if camera else None
        m = self.model
        self._trunk = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, R.TRUNK_BODY)
        base = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, "floating_base")
        self._qadr = int(m.jnt_qposadr[base])
        self._vadr = int(m.jnt_dofadr[base])
        self._feet = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, g) for g in R.FOOT_GEOMS])
        self.is_robot_geom = np.zeros(m.ngeom, dtype=bool)
        self.is_robot_geom[R.robot_geom_ids(m)] = True
        names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_GEOM, i) or "" for i in range(m.ngeom)]
        self.is_obstacle_geom = np.array([n.startswith("obs_") for n in names], dtype=bool)
        self._geom_code: list[int] = (self.is_robot_geom.astype(int) + 2 * self.is_obstacle_geom.astype(int)).tolist()
        self._ground = GroundMap(scene)
        self._rot9 = np.zeros(9)
        self._nsub = round(self.controller.control_dt_s / m.opt.timestep)
        self.goals = np.asarray(scene.goals, dtype=float)
        self.truth: StepTruth | None = None
        self._reset_counters()

    # ------------------------------------------------------------------ state
    @property
    def control_dt_s(self) -> float:
        """Seconds one `step` advances."""
        return self.controller.control_dt_s

    @property
    def time_s(self) -> float:
        return float(self.data.time)

    @property
    def goal_index(self) -> int:
        return self._goal_index

    @property
    def done(self) -> bool:
        """Every goal has been reached."""
        return self._goal_index >= len(self.goals)

    @property
    def goal_xy(self) -> np.ndarray:
        """The active goal (x, y); the last goal once all are reached."""
        return self.goals[min(self._goal_index, len(self.goals) - 1)].copy()

    def base_xy(self) -> np.ndarray:
        return self.data.qpos[self._qadr : self._qadr + 2].copy()

    def base_quat(self) -> np.ndarray:
        """Trunk orientation quaternion (w, x, y, z), MuJoCo order."""
        return self.data.qpos[self._qadr + 3 : self._qadr + 7].copy()

    def base_yaw(self) -> float:
        w, x, y, z = self.base_quat()
        return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))

    def base_velocity_world(self) -> np.ndarray:
        """Linear velocity of the trunk (vx, vy, vz) in the world frame, m/s."""
        return self.data.qvel[self._vadr : self._vadr + 3].copy()

    def base_rotation(self) -> np.ndarray:
        """Trunk rotation matrix (3, 3), body to world, from the current qpos (not the pre-step kinematics)."""
        mujoco.mju_quat2Mat(self._rot9, self.data.qpos[self._qadr + 3 : self._qadr + 7])
        return self._rot9.reshape(3, 3).copy()

    def base_position(self) -> np.ndarray:
        """Trunk centre (x, y, z) in the world frame, metres."""
        return self.data.qpos[self._qadr : self._qadr + 3].copy()

    def base_twist_body(self) -> tuple[np.ndarray, np.ndarray]:
        """(linear, angular) velocity of the trunk in its own frame, m/s and rad/s."""
        lin = self.base_rotation().T @ self.data.qvel[self._vadr : self._vadr + 3]
        ang = self.data.qvel[self._vadr + 3 : self._vadr + 6].copy()  # free joint: already body frame
        return lin, ang

    def body_velocity(self) -> np.ndarray:
        """Measured (vx, vy, yaw rate) in the body frame, as the planner observes it."""
        lin, ang = self.base_twist_body()
        return np.array([lin[0], lin[1], ang[2]])

    def feet_xy(self) -> np.ndarray:
        return self.data.geom_xpos[self._feet, :2].copy()

    def in_obstacle_contact(self) -> bool:
        """Whether any robot geom touches any obstacle geom right now."""
        n = self.data.ncon
        if n == 0:
            return False
        # Codes: robot 1, obstacle 2, anything else 0; a pair sums to 3 only for robot-obstacle. A Python
        # loop over the few contacts is faster than numpy indexing at this size (runs at every physics tick).
        code = self._geom_code
        return any(code[g1] + code[g2] == 3 for g1, g2 in self.data.contact.geom[:n].tolist())

    def render(self) -> RGBDFrame:
        """The head camera's current view."""
        if self.camera is None:
            raise ConfigError("this World was built with camera=None; pass a CameraConfig to render")
        return self.camera.render(self.data)

    # ------------------------------------------------------------------ stepping
    def _reset_counters(self) -> None:
        self._goal_index = 0
        self._goals_reached = 0
        self._path_length = 0.0
        self._pool_time = 0.0
        self._collision_time = 0.0
        self._collision_count = 0
        self._was_colliding = False

    def reset(self, settle: bool = True) -> StepTruth:
        """Put the robot at the scene's start pose, standing; restart goals and ground truth at time 0."""
        x, y, yaw = self.scene.start
        R.reset_to_stand(self.model, self.data, xy=(x, y), yaw_rad=yaw)
        self.controller.reset(self.data)
        if settle:
            for _ in range(round(SETTLE_S / self.control_dt_s)):
                self.controller.step(self.data, (0.0, 0.0, 0.0))
            self.controller.reset(self.data)
        self.data.time = 0.0
        self._reset_counters()
        self._prev_xy = self.base_xy()
        xy = self.base_xy()
        friction, on_pool = self._ground.friction_on_pool(np.vstack([xy, self.feet_xy()]))
        self.truth = self._truth(False, False, xy, float(friction[1:].mean()), bool(on_pool[0]))
        return self.truth

    def step(self, command: Sequence[float], on_physics_step: Callable[[], None] | None = None) -> StepTruth:
        """Track `command` (vx, vy, yaw rate; clamped by the controller) for one control period.

        Mirrors `TrotController.step` (compute targets, step physics, advance the gait clock) but steps
        physics one tick at a time so collisions are seen at every tick and `on_physics_step` (the recorder's
        200 Hz IMU sampler) can run in between.
        """
        ctrl = self.controller
        ctrl.compute(self.data, command)
        collided = False
        for _ in range(self._nsub):
            mujoco.mj_step(self.model, self.data)
            if self.in_obstacle_contact():
                collided = True
            if on_physics_step is not None:
                on_physics_step()
        ctrl.advance_clock()

        dt = self.control_dt_s
        xy = self.base_xy()
        self._path_length += float(np.hypot(*(xy - self._prev_xy)))
        self._prev_xy = xy
        points = np.vstack([xy, self.feet_xy()])
        friction, on_pool = self._ground.friction_on_pool(points)
        if on_pool[0]:
            self._pool_time += dt
        if collided:
            self._collision_time += dt
            if not self._was_colliding:
                self._collision_count += 1
        self._was_colliding = collided
        arrived = False
        if not self.done and float(np.hypot(*(xy - self.goals[self._goal_index]))) <= self.scene.goal_radius_m:
            arrived = True
            self._goal_index += 1
            self._goals_reached += 1
        self.truth = self._truth(collided, arrived, xy, float(friction[1:].mean()), bool(on_pool[0]))
        return self.truth

    def _truth(self, collided: bool, arrived: bool, xy: np.ndarray, friction: float, on_pool: bool) -> StepTruth:
        up_z = float(self.base_rotation()[2, 2])
        fallen = float(self.data.qpos[self._qadr + 2]) < FALL_HEIGHT_M or up_z < FALL_UPRIGHT
        return StepTruth(
            time_s=self.time_s,
            xy=(float(xy[0]), float(xy[1])),
            yaw_rad=self.base_yaw(),
            friction=friction,
            on_pool=on_pool,
            collided=collided,
            arrived=arrived,
            goals_reached=self._goals_reached,
            goal_index=self._goal_index,
            path_length_m=self._path_length,
            pool_time_s=self._pool_time,
            collision_time_s=self._collision_time,
            collision_count=self._collision_count,
            fallen=fallen,
        )


__all__ = ["FALL_HEIGHT_M", "FALL_UPRIGHT", "SETTLE_S", "GroundMap", "StepTruth", "World", "build_model"]
