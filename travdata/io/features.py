"""Names and shapes of the dataset features the rest of travdata relies on.

`travdata convert logs` writes these; `travdata relabel` and `travdata benchmark` read them. Keeping the
names in one module stops stringly-typed feature keys drifting apart across the package.
"""

from __future__ import annotations

IMAGES_PREFIX = "observation.images."
"""Every camera's feature is this plus the camera's name (LeRobot treats `observation.images.*` as images)."""
RGB = f"{IMAGES_PREFIX}rgb"
"""Colour video, uint8 (H, W, 3). The mapping's `cameras` block adds cameras as `observation.images.<name>`
(`camera_feature`); a camera's intrinsics, when its log has CameraInfo, are in its feature's
`info.camera_info` (dataset_features.CAMERA_INFO)."""
DEPTH = f"{IMAGES_PREFIX}depth"
"""Depth in metres (LeRobot depth video by default, float32 array as an option), shape (H, W) or (H, W, 1)."""
VELOCITY = "observation.velocity"
"""Measured body-frame (vx, vy, yaw rate) in m/s, m/s, rad/s, from odometry."""
POSE = "observation.pose"
"""(x, y, yaw) in the odometry frame, metres and radians."""
GOAL = "observation.goal"
"""Goal (x, y) in the odometry frame, metres."""
ACTION = "action"
"""Commanded body-frame (vx, vy, yaw rate) from /cmd_vel."""
IMU_ANGULAR_VELOCITY = "observation.imu.angular_velocity"
"""Gyro (wx, wy, wz) in rad/s, IMU frame."""
IMU_LINEAR_ACCELERATION = "observation.imu.linear_acceleration"
"""Accelerometer (ax, ay, az) in m/s^2, IMU frame."""
IMU_ORIENTATION = "observation.imu.orientation"
"""Orientation quaternion (x, y, z, w)."""
JOINT_POSITION = "observation.joints.position"
"""Joint angles in rad, in the order of the log's first JointState message."""
JOINT_VELOCITY = "observation.joints.velocity"
"""Joint velocities in rad/s, same order as JOINT_POSITION."""
LOCO_JOINT_TARGETS = "locomotion.joint_targets"
"""The locomotion controller's last joint position targets in rad (simulated or instrumented robots)."""
LOCO_GAIT_PHASE = "locomotion.gait_phase"
"""Gait phase in [0, 1)."""
LOCO_LAST_ACTION = "locomotion.last_action"
"""The locomotion policy's previous output (legged_gym's "last actions", joint-space, policy units), from the
topic the mapping's `last_action` role names (a Float32MultiArray or the JointState of the policy's output)."""
STATE = "observation.state"
"""One float32 vector of the proprioception above, the state feature LeRobot's policies (ACT, Diffusion, SAC)
read; its layout (which named feature fills which slice) is in the feature's `names` and meta/travdata.json."""
GT_FRICTION = "ground_truth.friction"
"""Sliding friction coefficient of the ground under the robot (simulation only)."""
GT_ON_POOL = "ground_truth.on_pool"
"""1.0 when the robot stands on low-friction pool ground (simulation only)."""
GT_COLLISION = "ground_truth.collision"
"""1.0 when the robot touches an obstacle (simulation only)."""

# Written by `travdata relabel` (travdata.label): the traversability cost and its parts, float32 (1,) each.
TRAV_COST = "traversability.cost"
"""T, the traversability cost of the frame (paper, Eq. trav_eq)."""
TRAV_VALUE = "traversability.value"
"""T_value, the value-based (or SysID-based) term of T."""
TRAV_SIGMA = "traversability.sigma"
"""The uncertainty of V_terrain (0 where the method has none)."""
TRAV_TRACK = "traversability.track"
"""T_track, the velocity-tracking error term of T."""
TRAV_WEIGHT = "traversability.weight"
"""w1 in [0, 1], the trust in T_value."""

# Written by `travdata relabel`: the planner reward of the step from frame t to t+1 (travdata.label.rewards).
REWARD_GOAL = "reward.goal"
"""The step's unweighted r_goal (progress towards the goal, plus the arrival bonus; travdata.io.planner_reward)."""
REWARD_FOV = "reward.fov"
"""The step's unweighted r_FoV (forward speed)."""
REWARD_TERRAIN = "reward.terrain"
"""The step's unweighted r_terrain = -T of frame t."""
NEXT_REWARD = "next.reward"
"""The step's weighted reward (LeRobot's name)."""
NEXT_DONE = "next.done"
"""bool: the step ends the episode by terminating it (LeRobot's name)."""
NEXT_TRUNCATED = "next.truncated"
"""bool: the episode is cut after the step without terminating (Gymnasium's `truncated`)."""

# LeRobot's own per-frame columns, present in every dataset.
TIMESTAMP = "timestamp"
"""Seconds since the episode's first frame, float32."""
FRAME_INDEX = "frame_index"
"""The frame's index within its episode."""
EPISODE_INDEX = "episode_index"
"""The episode the frame belongs to."""
INDEX = "index"
"""The frame's index within the dataset."""
TASK_INDEX = "task_index"
"""The frame's task (travdata writes one task)."""


def camera_feature(name: str) -> str:
    """The feature a camera named `name` writes: observation.images.<name>."""
    return f"{IMAGES_PREFIX}{name}"


__all__ = [
    "ACTION",
    "DEPTH",
    "EPISODE_INDEX",
    "FRAME_INDEX",
    "GOAL",
    "GT_COLLISION",
    "GT_FRICTION",
    "GT_ON_POOL",
    "IMAGES_PREFIX",
    "IMU_ANGULAR_VELOCITY",
    "IMU_LINEAR_ACCELERATION",
    "IMU_ORIENTATION",
    "INDEX",
    "JOINT_POSITION",
    "JOINT_VELOCITY",
    "LOCO_GAIT_PHASE",
    "LOCO_JOINT_TARGETS",
    "LOCO_LAST_ACTION",
    "NEXT_DONE",
    "NEXT_REWARD",
    "NEXT_TRUNCATED",
    "POSE",
    "REWARD_FOV",
    "REWARD_GOAL",
    "REWARD_TERRAIN",
    "RGB",
    "STATE",
    "TASK_INDEX",
    "TIMESTAMP",
    "TRAV_COST",
    "TRAV_SIGMA",
    "TRAV_TRACK",
    "TRAV_VALUE",
    "TRAV_WEIGHT",
    "VELOCITY",
    "camera_feature",
]
