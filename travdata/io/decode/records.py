"""The small records decoders return: one frozen dataclass per decoded message kind.

Times are integer nanoseconds (`stamp_ns`, from the message header; None for unstamped messages, where
the reader uses the log time). Lengths in metres, angles in radians, rates per second. Vector fields are
read-only float64 numpy arrays; records compare by identity (`eq=False`) because arrays do not compare
to a single bool.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class OdometrySample:
    """Planar state from nav_msgs/Odometry: pose in the odometry frame, twist in the body frame.

    ROS defines Odometry's twist in `child_frame_id`, the body frame, so `vx`, `vy` and `yaw_rate` are
    body-frame velocities as the dataset's `observation.velocity` wants them.
    """

    stamp_ns: int
    x: float
    """Position along the odometry frame's x axis, m."""
    y: float
    """Position along the odometry frame's y axis, m."""
    yaw: float
    """Heading about the odometry frame's z axis, rad in (-pi, pi]."""
    vx: float
    """Forward velocity in the body frame, m/s."""
    vy: float
    """Leftward velocity in the body frame, m/s."""
    yaw_rate: float
    """Angular velocity about the body z axis, rad/s."""


@dataclass(frozen=True)
class TwistSample:
    """A velocity command (geometry_msgs/Twist or TwistStamped), body frame."""

    stamp_ns: int | None
    """Header stamp for TwistStamped, None for a bare Twist."""
    vx: float
    """Commanded forward velocity, m/s."""
    vy: float
    """Commanded leftward velocity, m/s."""
    yaw_rate: float
    """Commanded angular velocity about z, rad/s."""


@dataclass(frozen=True)
class GoalSample:
    """A navigation goal position (geometry_msgs/PoseStamped or PointStamped), in its header's frame."""

    stamp_ns: int
    x: float
    """Goal x, m."""
    y: float
    """Goal y, m."""
    frame_id: str
    """The frame the goal is expressed in (the dataset expects the odometry frame)."""


@dataclass(frozen=True, eq=False)
class ImuSample:
    """sensor_msgs/Imu. Parts the IMU does not provide (covariance[0] == -1 per ROS, or an all-zero orientation)
    are all-NaN; every other value is finite."""

    stamp_ns: int
    orientation_xyzw: np.ndarray
    """(4,) orientation quaternion x, y, z, w."""
    angular_velocity: np.ndarray
    """(3,) rad/s about x, y, z."""
    linear_acceleration: np.ndarray
    """(3,) m/s^2 along x, y, z."""


@dataclass(frozen=True, eq=False)
class JointStateSample:
    """sensor_msgs/JointState. Each array has one value per name, or is empty when not published (velocity also
    when published as all-NaN). Position and velocity values are finite; effort is as recorded."""

    stamp_ns: int
    names: tuple[str, ...]
    position: np.ndarray
    """(N,) or (0,): rad or m."""
    velocity: np.ndarray
    """(N,) or (0,): rad/s or m/s."""
    effort: np.ndarray
    """(N,) or (0,): N m or N."""


@dataclass(frozen=True, eq=False)
class LocomotionStateSample:
    """travdata_msgs/LocomotionState: the locomotion controller's internal state."""

    stamp_ns: int
    joint_targets: np.ndarray
    """(J,) joint position targets the controller sends, rad."""
    gait_phase: float
    """Gait phase in [0, 1)."""
    command: np.ndarray
    """(3,) the velocity command the controller tracks: vx m/s, vy m/s, yaw rate rad/s."""


@dataclass(frozen=True, eq=False)
class ActionSample:
    """The locomotion policy's output (std_msgs Float32/Float64MultiArray, or JointState positions)."""

    stamp_ns: int | None
    """Header stamp for JointState, None for a MultiArray (the reader uses the log time)."""
    names: tuple[str, ...]
    """One name per value (JointState), or empty (MultiArray: the policy's order, unnamed)."""
    values: np.ndarray
    """(A,) finite action values, in the policy's units."""


@dataclass(frozen=True)
class GroundTruthSample:
    """travdata_msgs/GroundTruth: what a simulator knows and a real robot does not."""

    stamp_ns: int
    friction: float
    """Ground friction coefficient under the robot."""
    on_pool: bool
    """Whether the robot is in a water pool (low-friction terrain; time there is the traversability cost)."""
    collision: bool
    """Whether the robot collides with an obstacle."""
    goals_reached: int
    """Goals reached so far in the episode."""


__all__ = [
    "ActionSample",
    "GoalSample",
    "GroundTruthSample",
    "ImuSample",
    "JointStateSample",
    "LocomotionStateSample",
    "OdometrySample",
    "TwistSample",
]
