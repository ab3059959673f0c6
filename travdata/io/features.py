"""Names and shapes of the dataset features the rest of travdata relies on.

`travdata convert logs` writes these; `travdata relabel` and `travdata benchmark` read them. Keeping the
names in one module stops stringly-typed feature keys drifting apart across the package.
"""

from __future__ import annotations

RGB = "observation.images.rgb"
"""Colour video, uint8 (H, W, 3). The mapping's `cameras` block adds cameras as `observation.images.<name>`
(mapping.camera_feature); a camera's intrinsics, when its log has CameraInfo, are in its feature's
`info.camera_info` (dataset_features.CAMERA_INFO)."""
DEPTH = "observation.images.depth"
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

__all__ = [
    "ACTION",
    "DEPTH",
    "GOAL",
    "GT_COLLISION",
    "GT_FRICTION",
    "GT_ON_POOL",
    "IMU_ANGULAR_VELOCITY",
    "IMU_LINEAR_ACCELERATION",
    "IMU_ORIENTATION",
    "JOINT_POSITION",
    "JOINT_VELOCITY",
    "LOCO_GAIT_PHASE",
    "LOCO_JOINT_TARGETS",
    "LOCO_LAST_ACTION",
    "POSE",
    "RGB",
    "STATE",
    "VELOCITY",
]
