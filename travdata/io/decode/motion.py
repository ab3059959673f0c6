"""Odometry, velocity commands and goals: nav_msgs/Odometry, geometry_msgs/Twist(Stamped), goals.

Every value these return is finite: a NaN or infinite value in a used field raises `DecodeError` naming the
field (no role here has a "not provided" convention), and the reader adds file, topic and time.
"""

from __future__ import annotations

import math
from typing import Any

from travdata.io.decode.errors import DecodeError
from travdata.io.decode.records import GoalSample, OdometrySample, TwistSample
from travdata.io.decode.stamps import stamp_ns


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """Return the heading (rotation about z, rad in (-pi, pi]) of a quaternion, normalised or not.

    Uses atan2(2(wz + xy), w^2 + x^2 - y^2 - z^2), which is independent of the quaternion's norm, so
    slightly unnormalised quaternions from float32 pipelines give the right yaw. Raises `DecodeError`
    for a zero or non-finite quaternion.
    """
    norm_sq = x * x + y * y + z * z + w * w
    if not math.isfinite(norm_sq) or norm_sq == 0.0:
        raise DecodeError(f"orientation quaternion (x={x}, y={y}, z={z}, w={w}) is zero or not finite")
    return math.atan2(2.0 * (w * z + x * y), w * w + x * x - y * y - z * z)


def _check_finite(kind: str, **values: float) -> None:
    bad = {name: value for name, value in values.items() if not math.isfinite(value)}
    if bad:
        listed = ", ".join(f"{name}={value}" for name, value in bad.items())
        raise DecodeError(f"{kind} has non-finite values: {listed}")


def decode_odometry(msg: Any) -> OdometrySample:
    """Decode nav_msgs/Odometry into planar pose (odometry frame) and body-frame velocity.

    Raises `DecodeError` when a used value (position x, y, orientation, linear x, y, angular z) is NaN
    or infinite, or the orientation quaternion is zero.
    """
    position = msg.pose.pose.position
    q = msg.pose.pose.orientation
    linear = msg.twist.twist.linear
    angular = msg.twist.twist.angular
    values = {
        "position.x": float(position.x),
        "position.y": float(position.y),
        "orientation.x": float(q.x),
        "orientation.y": float(q.y),
        "orientation.z": float(q.z),
        "orientation.w": float(q.w),
        "linear.x": float(linear.x),
        "linear.y": float(linear.y),
        "angular.z": float(angular.z),
    }
    _check_finite("Odometry", **values)
    return OdometrySample(
        stamp_ns=stamp_ns(msg.header),
        x=values["position.x"],
        y=values["position.y"],
        yaw=yaw_from_quaternion(
            values["orientation.x"], values["orientation.y"], values["orientation.z"], values["orientation.w"]
        ),
        vx=values["linear.x"],
        vy=values["linear.y"],
        yaw_rate=values["angular.z"],
    )


def _twist(twist: Any, stamp: int | None, kind: str) -> TwistSample:
    vx, vy, yaw_rate = float(twist.linear.x), float(twist.linear.y), float(twist.angular.z)
    _check_finite(kind, vx=vx, vy=vy, yaw_rate=yaw_rate)
    return TwistSample(stamp_ns=stamp, vx=vx, vy=vy, yaw_rate=yaw_rate)


def decode_twist(msg: Any) -> TwistSample:
    """Decode geometry_msgs/Twist into a command (vx, vy, yaw rate); `stamp_ns` is None (no header).

    Raises `DecodeError` when linear x, y or angular z is NaN or infinite."""
    return _twist(msg, None, "Twist")


def decode_twist_stamped(msg: Any) -> TwistSample:
    """Decode geometry_msgs/TwistStamped into a command with its header stamp; NaN or inf raise as for Twist."""
    return _twist(msg.twist, stamp_ns(msg.header), "TwistStamped")


def _goal(point: Any, header: Any, kind: str) -> GoalSample:
    x, y = float(point.x), float(point.y)
    _check_finite(kind, x=x, y=y)
    return GoalSample(stamp_ns=stamp_ns(header), x=x, y=y, frame_id=str(header.frame_id))


def decode_pose_goal(msg: Any) -> GoalSample:
    """Decode a geometry_msgs/PoseStamped goal into its (x, y) position and frame; raises `DecodeError` when x
    or y is NaN or infinite (the orientation is not used)."""
    return _goal(msg.pose.position, msg.header, "PoseStamped goal")


def decode_point_goal(msg: Any) -> GoalSample:
    """Decode a geometry_msgs/PointStamped goal into its (x, y) position and frame; raises `DecodeError` when x
    or y is NaN or infinite."""
    return _goal(msg.point, msg.header, "PointStamped goal")


__all__ = [
    "decode_odometry",
    "decode_point_goal",
    "decode_pose_goal",
    "decode_twist",
    "decode_twist_stamped",
    "yaw_from_quaternion",
]
