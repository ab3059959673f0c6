"""Record a simulated run as a ROS log with the topics, types and rates of the recording contract.

A demonstrator drives the robot at 5 Hz through a scene; the log holds what a real Go1 would publish
(camera 15 Hz, odometry / joints 50 Hz, IMU 200 Hz, commands 5 Hz, goal 1 Hz and on every switch) plus the
controller's state and ground truth, so `travdata convert logs` ingests it like a real run. Header stamps
are simulation time plus `STAMP_OFFSET_NS`; each message's log time is its stamp plus 1 ms, except /cmd_vel
(a Twist, no header): it is logged at the instant the planner issues it, so the converter's 5 Hz grid, which
starts at the first command, falls exactly on the planner steps. Samples are
taken at physics ticks (2 ms), so 200 Hz IMU stamps alternate 4 ms / 6 ms gaps and camera stamps are the
first tick at or after each 1/15 s; stamps are always the true simulation time of the sampled state.

The run is an episode of the planner environment (`PlannerEnv.advance` with the demonstrator's commands), so
its 5 Hz planner steps start at the 5 Hz frames `travdata convert logs` makes of the log (0, 0.2, 0.4 s ...
of simulation time), and what the environment returned for every step (reward, its terms, termination) is
kept in `RecordSummary.steps`. The goal on /goal_pose is the one the robot is heading to; on the control
period that reaches it, the next goal is published at once (the recorded arrival that `travdata relabel
rewards` reads); after the last goal nothing more is published and the recording stops at the end of that
planner step. The log always runs one control period (20 ms) past its last planner step, so that every
stream brackets the last frame and the converter keeps it.

Frames are those a robot's driver stack publishes, so Foxglove's 3D panel and tf2 can place everything:
/tf carries odom -> base_link (the simulated trunk pose, as /odom) at the control rate; /tf_static (latched,
its one message first in the log) carries base_link -> camera_link (the MJCF camera's mount on the trunk,
x forward, y left, z up) and camera_link -> camera_optical_frame (z forward, x right, y down). Images are
stamped in camera_optical_frame, and each image has a CameraInfo beside it with the same stamp (see
`pinhole_intrinsics`). The scene spec and run settings travel inside MCAP logs as the Metadata record
`travdata.scene` and inside rosbag2 folders as metadata.yaml custom_data (`travdata.scene/...`); every
recording also writes them to `<out>.scene.json`, which ROS1 bags need (they have no metadata records) and
`travdata sim view` still reads.
"""

from __future__ import annotations

import dataclasses
import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader

from travdata.errors import ConfigError
from travdata.io.logs.log_writer import LogWriter
from travdata.io.logs.msgs import GROUND_TRUTH_TYPE, LOCOMOTION_STATE_TYPE, TF_MESSAGE_TYPE
from travdata.io.output_dir import check_output_file, check_output_log
from travdata.io.provenance import PROVENANCE_KEY, current_provenance
from travdata.sim import robot as R
from travdata.sim.camera import DEFAULT_CAMERA, CameraConfig, RGBDFrame
from travdata.sim.controller import COMMAND_HIGH, COMMAND_LOW
from travdata.sim.demonstrators import Demonstrator, PolicyDemonstrator, make_demonstrator
from travdata.sim.planner_env import PLANNER_HZ, ObservationBuilder, PlannerEnv, PlannerEnvConfig, TerrainCost
from travdata.sim.robot import TRUNK_BODY
from travdata.sim.scene import SceneSpec, generate_scene
from travdata.sim.world import StepTruth, World

STAMP_OFFSET_NS = 1_700_000_000 * 1_000_000_000
"""Simulation time 0 is this ROS time."""
LOG_DELAY_NS = 1_000_000
"""Log (receive) time = header stamp + 1 ms."""
RECORD_FORMATS = ("mcap", "rosbag2", "ros1")
"""mcap: one plain ROS2 .mcap file; rosbag2: a sqlite3 rosbag2 folder; ros1: a .bag file."""

TOPICS: dict[str, tuple[str, float]] = {
    "/camera/color/image_raw": ("sensor_msgs/msg/Image", 15.0),
    "/camera/depth/image_rect_raw": ("sensor_msgs/msg/Image", 15.0),
    "/camera/color/camera_info": ("sensor_msgs/msg/CameraInfo", 15.0),
    "/camera/depth/camera_info": ("sensor_msgs/msg/CameraInfo", 15.0),
    "/tf": (TF_MESSAGE_TYPE, 50.0),
    "/tf_static": (TF_MESSAGE_TYPE, 0.0),
    "/odom": ("nav_msgs/msg/Odometry", 50.0),
    "/cmd_vel": ("geometry_msgs/msg/Twist", 5.0),
    "/imu/data": ("sensor_msgs/msg/Imu", 200.0),
    "/joint_states": ("sensor_msgs/msg/JointState", 50.0),
    "/goal_pose": ("geometry_msgs/msg/PoseStamped", 1.0),
    "/locomotion/state": (LOCOMOTION_STATE_TYPE, 50.0),
    "/ground_truth": (GROUND_TRUTH_TYPE, 50.0),
}
"""Topic -> (message type, nominal rate in Hz). /goal_pose also fires on every goal switch; /tf_static (rate 0)
is latched and published once, first."""

CAMERA_HZ = 15.0
IMU_HZ = 200.0
GOAL_HZ = 1.0
FRAME_ODOM = "odom"
FRAME_BASE = "base_link"
"""The trunk body frame: /odom's child_frame_id, IMU, joints and controller state."""
FRAME_CAMERA = "camera_link"
"""The head camera's mount: origin at the MJCF camera, x along the optical axis, y left, z up (REP 103)."""
FRAME_OPTICAL = "camera_optical_frame"
"""The head camera's optical frame (REP 103): z forward, x right, y down; the frame of images and CameraInfo."""
SCENE_METADATA = "travdata.scene"
"""Name of the MCAP Metadata record (and rosbag2 custom_data prefix) holding the scene spec and run settings."""
_LINK_FROM_OPTICAL = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
"""Rotation camera_link <- camera_optical_frame: its columns are the optical x, y, z axes in camera_link."""
_OPTICAL_FROM_MUJOCO = np.diag([1.0, -1.0, -1.0])
"""A MuJoCo camera looks along -z with y up; the optical frame is it turned half a turn about x."""


@dataclass(frozen=True)
class EnvSteps:
    """What the planner environment returned for each 5 Hz step of a recording, (n,) arrays each.

    Step k runs from simulation time k / 5 s, i.e. from frame k of the log converted at 5 Hz.
    """

    start_s: np.ndarray
    reward: np.ndarray
    terminated: np.ndarray
    arrived: np.ndarray
    """Whether the step reached its goal (the arrival bonus is in its r_goal)."""
    terms: dict[str, np.ndarray]
    """Unweighted reward terms (`travdata.io.planner_reward.TERMS`)."""
    command: np.ndarray
    """(n, 3) the command each step tracked (what /cmd_vel carries at its start)."""


@dataclass(frozen=True)
class RecordSummary:
    """What a recording produced."""

    path: Path
    fmt: str
    scene: str
    demonstrator: str
    seconds: float
    """Simulated seconds recorded (less than asked if all goals were reached or the robot fell)."""
    messages: dict[str, int] = field(default_factory=dict)
    goals_reached: int = 0
    collision_count: int = 0
    pool_time_s: float = 0.0
    path_length_m: float = 0.0
    fallen: bool = False
    trajectory_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    """Base (x, y) at 50 Hz, for `travdata sim view`."""
    steps: EnvSteps | None = None
    """The planner environment's per-step outputs (reward, terms, termination)."""


def sidecar_path(out: Path) -> Path:
    """The scene file `record` writes beside the log `out`: `<out>.scene.json`."""
    return out.with_name(out.name + ".scene.json")


def _check_path(out: Path, fmt: str, overwrite: bool) -> None:
    """Refuse a bad format or suffix, and an existing log or scene file unless `overwrite` (then only a log)."""
    if fmt not in RECORD_FORMATS:
        raise ConfigError(f"unknown recording format {fmt!r}; choose one of {RECORD_FORMATS}")
    if fmt == "ros1" and out.suffix != ".bag":
        raise ConfigError(f"{out}: a ros1 recording must end in .bag (readers pick the format from it)")
    if fmt == "mcap" and out.suffix != ".mcap":
        raise ConfigError(f"{out}: an mcap recording must end in .mcap")
    if fmt == "rosbag2" and out.suffix in (".bag", ".mcap"):
        raise ConfigError(f"{out}: a rosbag2 recording is a folder; drop the {out.suffix} suffix")
    check_output_log(out, [], overwrite, folder=fmt == "rosbag2")
    check_output_file(sidecar_path(out), [], overwrite, what="scene file")


def pinhole_intrinsics(fovy_deg: float, width: int, height: int) -> np.ndarray:
    """The (3, 3) camera matrix K of an ideal pinhole camera with vertical field of view `fovy_deg`.

    fy = (height / 2) / tan(fovy / 2) pixels, fx = fy (square pixels), and the principal point at the image
    centre in ROS's pixel convention (integer coordinates at pixel centres): cx = (width - 1) / 2,
    cy = (height - 1) / 2. That is exactly how `travdata.sim.camera.RGBDCamera` casts its rays (pixel i's
    ray crosses the image plane at (i + 0.5 - width / 2) / f) and how MuJoCo's GL frustum samples pixels.
    """
    if not 0.0 < fovy_deg < 180.0 or width < 1 or height < 1:
        raise ConfigError(f"camera fovy {fovy_deg} deg and size {width}x{height}: need 0 < fovy < 180 and size >= 1")
    f = (height / 2.0) / np.tan(np.deg2rad(fovy_deg) / 2.0)
    return np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]])


def camera_mount(model: Any, camera: str) -> tuple[np.ndarray, np.ndarray]:
    """base_link -> camera_link of the MJCF camera `camera`: translation (3,) in metres and rotation (3, 3).

    The rotation's columns are camera_link's axes (x forward along the optical axis, y left, z up) in the
    trunk frame. Raises ConfigError when the camera is missing or not mounted on the trunk itself.
    """
    cam = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_CAMERA, camera)
    trunk = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, TRUNK_BODY)
    if cam < 0:
        raise ConfigError(f"robot model has no camera {camera!r}; set CameraConfig.camera")
    if int(model.cam_bodyid[cam]) != trunk:
        raise ConfigError(f"camera {camera!r} is not mounted on the {TRUNK_BODY!r} body; /tf expects it there")
    rot9 = np.zeros(9)
    mujoco.mju_quat2Mat(rot9, np.asarray(model.cam_quat[cam], dtype=np.float64))
    base_from_optical = rot9.reshape(3, 3) @ _OPTICAL_FROM_MUJOCO
    return np.asarray(model.cam_pos[cam], dtype=np.float64).copy(), base_from_optical @ _LINK_FROM_OPTICAL.T


def _mat_to_quat_wxyz(rot: np.ndarray) -> np.ndarray:
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot, dtype=np.float64).reshape(-1))
    return quat


class _Recorder:
    """Turns simulator state into contract messages on one LogWriter."""

    def __init__(self, writer: LogWriter, world: World) -> None:
        self.w = writer
        self.world = world
        m = world.model
        self.counts: Counter[str] = Counter()
        self._act = R.actuator_indices(m)
        self._qidx = R.joint_qpos_indices(m)
        self._didx = R.joint_dof_indices(m)
        self._names = list(R.JOINT_NAMES)

        def adr(name: str) -> slice:
            i = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name)
            if i < 0:
                raise ConfigError(f"robot model lacks sensor {name!r} needed for /imu/data")
            a = int(m.sensor_adr[i])
            return slice(a, a + int(m.sensor_dim[i]))

        self._gyro, self._acc, self._quat = adr("imu_gyro"), adr("imu_acc"), adr("imu_quat")
        self._zero9 = np.zeros(9)
        self._zero36 = np.zeros(36)
        if world.camera is None:
            raise ConfigError("a recording needs the head camera; build the World with a CameraConfig")
        cam = world.camera.config
        self._cam_size = (cam.width, cam.height)
        fovy = float(m.cam_fovy[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, cam.camera)])
        self.K = pinhole_intrinsics(fovy, cam.width, cam.height)
        self.mount = camera_mount(m, cam.camera)

    def _transform(self, stamp_ns: int, parent: str, child: str, xyz: np.ndarray, wxyz: np.ndarray) -> Any:
        w = self.w
        return w.msg(
            "geometry_msgs/msg/TransformStamped",
            header=w.header(stamp_ns, parent),
            child_frame_id=child,
            transform=w.msg("geometry_msgs/msg/Transform", translation=self._vec3(xyz), rotation=self._quat_ros(wxyz)),
        )

    def tf_static(self) -> None:
        """/tf_static once, logged first (at the log's start time): the camera's mount and its optical frame."""
        stamp = self.stamp_ns()
        pos, base_from_link = self.mount
        transforms = [
            self._transform(stamp, FRAME_BASE, FRAME_CAMERA, pos, _mat_to_quat_wxyz(base_from_link)),
            self._transform(stamp, FRAME_CAMERA, FRAME_OPTICAL, np.zeros(3), _mat_to_quat_wxyz(_LINK_FROM_OPTICAL)),
        ]
        message = self.w.msg(TF_MESSAGE_TYPE, transforms=transforms)
        self.w.write("/tf_static", TF_MESSAGE_TYPE, stamp, message, latched=True)
        self.counts["/tf_static"] += 1

    def camera_info(self, topic: str, stamp_ns: int) -> None:
        """A CameraInfo for an image stamped `stamp_ns`: plumb_bob with zero distortion, K and P from the fov."""
        w = self.w
        width, height = self._cam_size
        k = self.K.reshape(-1)
        p = np.hstack([self.K, np.zeros((3, 1))]).reshape(-1)
        matrices = {"D": np.zeros(5), "K": k, "R": np.eye(3).reshape(-1), "P": p}
        if not w.ros1:  # ROS2 spells the matrices in lower case
            matrices = {name.lower(): value for name, value in matrices.items()}
        roi = w.msg("sensor_msgs/msg/RegionOfInterest", x_offset=0, y_offset=0, height=0, width=0, do_rectify=False)
        info = w.msg(
            "sensor_msgs/msg/CameraInfo",
            header=w.header(stamp_ns, FRAME_OPTICAL),
            height=height,
            width=width,
            distortion_model="plumb_bob",
            binning_x=0,
            binning_y=0,
            roi=roi,
            **matrices,
        )
        self._put(topic, stamp_ns, info)

    def stamp_ns(self, lag_s: float = 0.0) -> int:
        """ROS time of the current simulation time minus `lag_s`."""
        return STAMP_OFFSET_NS + round((self.world.time_s - lag_s) * 1e9)

    def _put(self, topic: str, stamp_ns: int, message: Any, delay_ns: int = LOG_DELAY_NS) -> None:
        self.w.write(topic, TOPICS[topic][0], stamp_ns + delay_ns, message)
        self.counts[topic] += 1

    def _vec3(self, v: np.ndarray) -> Any:
        return self.w.msg("geometry_msgs/msg/Vector3", x=float(v[0]), y=float(v[1]), z=float(v[2]))

    def _quat_ros(self, wxyz: np.ndarray) -> Any:
        w, x, y, z = (float(c) for c in wxyz)
        return self.w.msg("geometry_msgs/msg/Quaternion", x=x, y=y, z=z, w=w)

    def images(self, frame: RGBDFrame, lag_s: float) -> None:
        stamp = self.stamp_ns(lag_s)
        h, wd = frame.rgb.shape[:2]
        header = self.w.header(stamp, FRAME_OPTICAL)
        rgb = self.w.msg(
            "sensor_msgs/msg/Image",
            header=header,
            height=h,
            width=wd,
            encoding="rgb8",
            is_bigendian=0,
            step=wd * 3,
            data=np.ascontiguousarray(frame.rgb).reshape(-1),
        )
        self._put("/camera/color/image_raw", stamp, rgb)
        depth = frame.depth_mm().astype("<u2")
        dmsg = self.w.msg(
            "sensor_msgs/msg/Image",
            header=self.w.header(stamp, FRAME_OPTICAL),
            height=h,
            width=wd,
            encoding="16UC1",
            is_bigendian=0,
            step=wd * 2,
            data=np.frombuffer(depth.tobytes(), np.uint8),
        )
        self._put("/camera/depth/image_rect_raw", stamp, dmsg)
        self.camera_info("/camera/color/camera_info", stamp)
        self.camera_info("/camera/depth/camera_info", stamp)

    def imu(self, lag_s: float) -> None:
        d = self.world.data
        stamp = self.stamp_ns(lag_s)
        msg = self.w.msg(
            "sensor_msgs/msg/Imu",
            header=self.w.header(stamp, FRAME_BASE),
            orientation=self._quat_ros(d.sensordata[self._quat]),
            orientation_covariance=self._zero9,
            angular_velocity=self._vec3(d.sensordata[self._gyro]),
            angular_velocity_covariance=self._zero9,
            linear_acceleration=self._vec3(d.sensordata[self._acc]),
            linear_acceleration_covariance=self._zero9,
        )
        self._put("/imu/data", stamp, msg)

    def control_topics(self) -> None:
        """/odom, /joint_states, /locomotion/state and /ground_truth for the current tick (50 Hz)."""
        world, d, w = self.world, self.world.data, self.w
        stamp = self.stamp_ns()
        pos = world.base_position()
        lin, ang = world.base_twist_body()
        pose = w.msg(
            "geometry_msgs/msg/PoseWithCovariance",
            pose=w.msg(
                "geometry_msgs/msg/Pose",
                position=w.msg("geometry_msgs/msg/Point", x=float(pos[0]), y=float(pos[1]), z=float(pos[2])),
                orientation=self._quat_ros(world.base_quat()),
            ),
            covariance=self._zero36,
        )
        twist = w.msg(
            "geometry_msgs/msg/TwistWithCovariance",
            twist=w.msg("geometry_msgs/msg/Twist", linear=self._vec3(lin), angular=self._vec3(ang)),
            covariance=self._zero36,
        )
        odom = w.msg(
            "nav_msgs/msg/Odometry",
            header=w.header(stamp, FRAME_ODOM),
            child_frame_id=FRAME_BASE,
            pose=pose,
            twist=twist,
        )
        self._put("/odom", stamp, odom)
        tf = w.msg(TF_MESSAGE_TYPE, transforms=[self._transform(stamp, FRAME_ODOM, FRAME_BASE, pos, world.base_quat())])
        self._put("/tf", stamp, tf)
        joints = w.msg(
            "sensor_msgs/msg/JointState",
            header=w.header(stamp, FRAME_BASE),
            name=self._names,
            position=np.asarray(d.qpos[self._qidx], dtype=np.float64),
            velocity=np.asarray(d.qvel[self._didx], dtype=np.float64),
            effort=np.asarray(d.actuator_force[self._act], dtype=np.float64),
        )
        self._put("/joint_states", stamp, joints)
        ctrl = world.controller
        loco = w.msg(
            LOCOMOTION_STATE_TYPE,
            header=w.header(stamp, FRAME_BASE),
            joint_targets=np.asarray(ctrl.joint_targets, dtype=np.float32),
            gait_phase=float(ctrl.gait_phase),
            command=np.asarray(ctrl.command, dtype=np.float32),
        )
        self._put("/locomotion/state", stamp, loco)
        truth = world.truth
        assert truth is not None
        gt = w.msg(
            GROUND_TRUTH_TYPE,
            header=w.header(stamp, FRAME_ODOM),
            friction=float(truth.friction),
            on_pool=bool(truth.on_pool),
            collision=bool(truth.collided),
            goals_reached=int(truth.goals_reached),
        )
        self._put("/ground_truth", stamp, gt)

    def cmd_vel(self, command: np.ndarray) -> None:
        w = self.w
        twist = w.msg(
            "geometry_msgs/msg/Twist",
            linear=self._vec3((command[0], command[1], 0.0)),
            angular=self._vec3((0.0, 0.0, command[2])),
        )
        self._put("/cmd_vel", self.stamp_ns(), twist, delay_ns=0)  # logged as issued: see the module docstring

    def goal(self) -> None:
        w = self.w
        stamp = self.stamp_ns()
        g = self.world.goal_xy
        pose = w.msg(
            "geometry_msgs/msg/Pose",
            position=w.msg("geometry_msgs/msg/Point", x=float(g[0]), y=float(g[1]), z=0.0),
            orientation=w.msg("geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=0.0, w=1.0),
        )
        self._put(
            "/goal_pose",
            stamp,
            w.msg("geometry_msgs/msg/PoseStamped", header=w.header(stamp, FRAME_ODOM), pose=pose),
        )


def record(
    out: Path,
    *,
    scene: str | SceneSpec = "train",
    demonstrator: str | Demonstrator = "human",
    seconds: float = 30.0,
    fmt: str = "mcap",
    seed: int = 0,
    camera: CameraConfig = DEFAULT_CAMERA,
    planner_config: PlannerEnvConfig | None = None,
    terrain_cost: TerrainCost | None = None,
    overwrite: bool = False,
) -> RecordSummary:
    """Drive `demonstrator` through `scene` for `seconds` of simulated time and write the log to `out`.

    `seed` seeds the demonstrator's noise (the scene has its own seed). Stops early when every goal is
    reached (at the end of that planner step) or the robot falls. Writes `<out>.scene.json` next to the log
    (scene spec and run settings). `planner_config` sets the planner environment the run steps (its reward
    weights, and the observation a `PolicyDemonstrator` sees; default: PlannerEnvConfig with this camera);
    `terrain_cost` is its r_terrain hook (None: T = 0). Refuses (ConfigError, before simulating) an existing
    `out` or scene file unless `overwrite`, and even then anything at `out` that is not a log of this kind (a
    rosbag2 folder for fmt="rosbag2", a file otherwise).
    """
    out = Path(out)
    _check_path(out, fmt, overwrite)
    spec = generate_scene(scene) if isinstance(scene, str) else scene
    demo = make_demonstrator(demonstrator) if isinstance(demonstrator, str) else demonstrator
    demo_name = demonstrator if isinstance(demonstrator, str) else type(demonstrator).__name__
    if seconds <= 0:
        raise ConfigError(f"--seconds must be positive, got {seconds}")
    config = planner_config or PlannerEnvConfig(scene=spec.name, camera=camera)
    env = PlannerEnv(dataclasses.replace(config, camera=camera), scene=spec, terrain_cost=terrain_cost)
    world = env.world
    n_control = round(1.0 / (PLANNER_HZ * world.control_dt_s))
    if config.control_per_step != n_control:
        raise ConfigError(f"a recording steps the planner at {PLANNER_HZ:g} Hz: control_per_step must be {n_control}, "
                          f"got {config.control_per_step}")
    env.reset()
    demo.reset(world, seed)
    builder = None
    if isinstance(demo, PolicyDemonstrator):
        builder = ObservationBuilder(config)
        builder.reset(world.render())
    prev_action = np.zeros(3)
    trajectory: list[tuple[float, float]] = []
    rows: list[tuple[float, float, bool, bool, dict[str, float], np.ndarray]] = []
    dt_cam, dt_imu, dt_goal = 1.0 / CAMERA_HZ, 1.0 / IMU_HZ, 1.0 / GOAL_HZ
    eps = 1e-9
    tick_s = float(world.model.opt.timestep)
    with LogWriter(out, fmt) as writer:
        rec = _Recorder(writer, world)
        next_cam, next_imu, next_goal = 0.0, 0.0, 0.0

        def tick() -> None:
            nonlocal next_cam, next_imu
            # After mj_step, sensor readings and camera poses belong to the state one tick earlier (MuJoCo
            # computes them before integrating), so they are stamped with that earlier time.
            t = world.time_s - tick_s
            if t >= next_imu - eps:
                rec.imu(tick_s)
                next_imu += dt_imu
            if t >= next_cam - eps:
                rec.images(world.render(), tick_s)
                next_cam += dt_cam

        def control(truth: StepTruth) -> None:
            nonlocal next_goal
            rec.control_topics()
            trajectory.append(truth.xy)
            if truth.arrived or world.time_s >= next_goal - eps:
                if not world.done:
                    rec.goal()
                if world.time_s >= next_goal - eps:
                    next_goal += dt_goal

        rec.tf_static()
        rec.control_topics()
        rec.goal()
        next_goal = dt_goal
        fallen = False
        command = np.zeros(3)
        for _ in range(round(seconds * PLANNER_HZ)):
            obs = builder.build(world, prev_action) if builder is not None else None
            command = np.clip(np.asarray(demo.command(world, obs), dtype=float), COMMAND_LOW, COMMAND_HIGH)
            start_s = world.time_s
            rec.cmd_vel(command)
            reward, terminated, _truncated, info = env.advance(command, on_control=control, on_physics=tick)
            command, prev_action = info["command"], info["action"]
            rows.append((start_s, reward, terminated, bool(info["arrived_any"]), info["reward_terms"], command))
            if builder is not None:
                builder.push(world.render())
            fallen = bool(info["fallen"])
            if terminated:
                break
        seconds_run = world.time_s
        if not fallen:  # one control period more, so the last 5 Hz frame is bracketed by every stream
            control(world.step(command, on_physics_step=tick))
        scene_doc = {
            "scene": spec.to_dict(),
            "demonstrator": demo_name,
            "seed": seed,
            "format": fmt,
            "seconds": seconds_run,
            "camera": dataclasses.asdict(camera),
            "travdata_version": current_provenance().travdata_version,
            PROVENANCE_KEY: current_provenance().to_dict(),
        }
        writer.add_metadata(SCENE_METADATA, _scene_metadata(scene_doc))
    truth = world.truth
    assert truth is not None
    sidecar = sidecar_path(out)
    partial = sidecar.with_name(f".{sidecar.name}.partial")
    partial.write_text(json.dumps(scene_doc, indent=1))
    partial.replace(sidecar)
    return RecordSummary(
        path=out,
        fmt=fmt,
        scene=spec.name,
        demonstrator=demo_name,
        seconds=seconds_run,
        messages=dict(rec.counts),
        goals_reached=truth.goals_reached,
        collision_count=truth.collision_count,
        pool_time_s=truth.pool_time_s,
        path_length_m=truth.path_length_m,
        fallen=truth.fallen,
        trajectory_xy=np.asarray(trajectory, dtype=float).reshape(-1, 2),
        steps=_env_steps(rows),
    )


def _scene_metadata(scene_doc: dict[str, Any]) -> dict[str, str]:
    """The scene document as MCAP metadata (strings only): "scene" holds the spec's JSON, "recording" the rest."""
    rest = {k: v for k, v in scene_doc.items() if k != "scene"}
    return {"scene": json.dumps(scene_doc["scene"]), "recording": json.dumps(rest)}


def read_scene_info(log: Path) -> dict[str, Any]:
    """The scene document of a recording (`"scene"`: the spec's dict, plus the run settings `record` wrote).

    Read from inside the log where it has one (the MCAP Metadata record `travdata.scene`, a rosbag2 folder's
    custom_data), else from the `<log>.scene.json` beside it (ROS1 bags, and logs recorded before this
    version). Raises ConfigError naming the log when neither holds it.
    """
    log = Path(log)
    found: dict[str, str] | None = None
    try:
        if log.is_file() and log.suffix == ".mcap":
            with log.open("rb") as stream:
                reader = make_reader(stream)
                for record in reader.iter_metadata():
                    if record.name == SCENE_METADATA:
                        found = dict(record.metadata)
        elif (log / "metadata.yaml").is_file():
            # rosbags' Reader does not expose custom_data; metadata.yaml is plain YAML.
            info = yaml.safe_load((log / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
            custom = info.get("custom_data") or {}
            prefix = SCENE_METADATA + "/"
            found = {k[len(prefix):]: v for k, v in custom.items() if k.startswith(prefix)} or None
        if found is not None:
            return {"scene": json.loads(found["scene"]), **json.loads(found.get("recording", "{}"))}
    except (OSError, KeyError, TypeError, ValueError, McapError, yaml.YAMLError) as exc:
        raise ConfigError(f"{log}: its {SCENE_METADATA} metadata cannot be read ({exc}); re-record it") from exc
    sidecar = sidecar_path(log)
    if not sidecar.exists():
        raise ConfigError(
            f"{log}: no {SCENE_METADATA} metadata inside and no {sidecar.name} beside it; "
            "give a log recorded by `travdata sim record`"
        )
    try:
        return json.loads(sidecar.read_text())
    except (OSError, ValueError) as exc:
        raise ConfigError(f"{sidecar}: not a readable scene file ({exc})") from exc


def _env_steps(rows: list[tuple[float, float, bool, bool, dict[str, float], np.ndarray]]) -> EnvSteps:
    names = list(rows[0][4]) if rows else []
    return EnvSteps(
        start_s=np.array([r[0] for r in rows], dtype=float),
        reward=np.array([r[1] for r in rows], dtype=float),
        terminated=np.array([r[2] for r in rows], dtype=bool),
        arrived=np.array([r[3] for r in rows], dtype=bool),
        terms={k: np.array([r[4][k] for r in rows], dtype=float) for k in names},
        command=np.array([r[5] for r in rows], dtype=float).reshape(-1, 3),
    )


__all__ = [
    "FRAME_BASE", "FRAME_CAMERA", "FRAME_ODOM", "FRAME_OPTICAL", "LOG_DELAY_NS", "RECORD_FORMATS", "SCENE_METADATA",
    "STAMP_OFFSET_NS", "TOPICS", "EnvSteps", "RecordSummary", "camera_mount", "pinhole_intrinsics", "read_scene_info",
    "record", "sidecar_path",
]
