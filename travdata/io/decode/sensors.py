"""Proprioception and travdata's own messages: sensor_msgs/Imu, sensor_msgs/JointState,
travdata_msgs/LocomotionState and travdata_msgs/GroundTruth.

Every value these return is finite unless a policy below says it is "not provided" (NaN or empty); a NaN or
infinite value anywhere else raises `DecodeError` naming the field (and joint), which the log reader extends
with file, topic and time. Policies, per message:

- Imu: a part whose covariance[0] is -1 (ROS's mark for "not provided") comes out all-NaN, whatever its values;
  an all-zero orientation quaternion (drivers without an orientation estimate that do not set the mark) is
  treated the same way. Any other NaN or inf in orientation, angular velocity or linear acceleration raises.
- JointState: position must be finite. A velocity array that is entirely NaN (drivers that do not measure
  velocity) is treated as not published and comes out empty, like an empty one; a velocity with some NaN or
  any inf raises. Effort is not checked (drivers leave it NaN and travdata stores no effort).
- LocomotionState: joint targets, gait phase and command must be finite.
- GroundTruth: friction must be finite.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from travdata.io.decode.errors import DecodeError
from travdata.io.decode.records import (
    GroundTruthSample,
    ImuSample,
    JointStateSample,
    LocomotionStateSample,
)
from travdata.io.decode.stamps import stamp_ns


def _frozen(values: Any, field: str, length: int | None = None) -> np.ndarray:
    """Return a numeric field (ndarray, list or tuple) as a read-only float64 copy of the given length."""
    try:
        array = np.array(values, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise DecodeError(f"field {field!r} is not numeric: {exc}") from exc
    if length is not None and array.size != length:
        raise DecodeError(f"field {field!r} has {array.size} values, expected {length}")
    array.flags.writeable = False
    return array


def _require_finite(kind: str, field: str, values: np.ndarray, labels: tuple[str, ...] | None = None) -> None:
    """Raise `DecodeError` listing the non-finite elements of `values` (labelled by `labels` or index)."""
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        names = labels if labels is not None else tuple(str(i) for i in range(values.size))
        listed = ", ".join(f"{names[i]}={values[i]}" for i in bad[:6]) + (", ..." if bad.size > 6 else "")
        raise DecodeError(f"{kind} {field} has non-finite values: {listed}")


def _not_provided(shape: tuple[int, ...]) -> np.ndarray:
    vector = np.full(shape, np.nan)
    vector.flags.writeable = False
    return vector


def _imu_part(values: np.ndarray, covariance: Any, field: str, labels: tuple[str, ...]) -> np.ndarray:
    """One Imu vector: all-NaN when marked not provided (covariance[0] == -1), else checked finite."""
    if len(covariance) and float(covariance[0]) == -1.0:
        return _not_provided(values.shape)
    _require_finite("Imu", field, values, labels)
    return values


def decode_imu(msg: Any) -> ImuSample:
    """Decode sensor_msgs/Imu into orientation (x, y, z, w), angular velocity (rad/s) and acceleration (m/s^2).

    A part marked as not provided (its covariance[0] == -1, the ROS convention) comes out all-NaN, and so does
    an all-zero orientation quaternion (no orientation estimate). Raises `DecodeError` for any other NaN or
    infinite value, naming the field and component; set covariance[0] = -1 in the recording for parts the IMU
    does not measure.
    """
    q = msg.orientation
    w = msg.angular_velocity
    a = msg.linear_acceleration
    orientation = _frozen([q.x, q.y, q.z, q.w], "orientation")
    if not orientation.any():
        orientation = _not_provided(orientation.shape)
    else:
        orientation = _imu_part(orientation, msg.orientation_covariance, "orientation", ("x", "y", "z", "w"))
    return ImuSample(
        stamp_ns=stamp_ns(msg.header),
        orientation_xyzw=orientation,
        angular_velocity=_imu_part(_frozen([w.x, w.y, w.z], "angular_velocity"), msg.angular_velocity_covariance,
                                   "angular_velocity", ("x", "y", "z")),
        linear_acceleration=_imu_part(_frozen([a.x, a.y, a.z], "linear_acceleration"),
                                      msg.linear_acceleration_covariance, "linear_acceleration", ("x", "y", "z")),
    )


def decode_joint_state(msg: Any) -> JointStateSample:
    """Decode sensor_msgs/JointState; each of position, velocity, effort has one value per name or none.

    Raises `DecodeError` when an array is neither empty nor as long as `name`, as the ROS message
    definition requires, and for a NaN or infinite position (naming the joint). A velocity that is NaN for
    every joint means "not measured" and comes out empty; one NaN among finite velocities, or an infinite one,
    raises. Effort is returned as recorded (NaN allowed: travdata does not store it).
    """
    names = tuple(str(name) for name in msg.name)
    arrays = {}
    for field in ("position", "velocity", "effort"):
        array = _frozen(getattr(msg, field), field)
        if array.size not in (0, len(names)):
            raise DecodeError(
                f"JointState {field} has {array.size} values for {len(names)} joint names "
                "(expected one per name, or none)"
            )
        arrays[field] = array
    if arrays["velocity"].size and np.isnan(arrays["velocity"]).all():
        arrays["velocity"] = _frozen([], "velocity")
    _require_finite("JointState", "position", arrays["position"], names)
    _require_finite("JointState", "velocity", arrays["velocity"], names)
    return JointStateSample(stamp_ns=stamp_ns(msg.header), names=names, **arrays)


def decode_locomotion_state(msg: Any) -> LocomotionStateSample:
    """Decode travdata_msgs/LocomotionState (definition in travdata.io.logs.msgs); raises `DecodeError` for a NaN or
    infinite joint target, gait phase or command."""
    joint_targets = _frozen(msg.joint_targets, "joint_targets")
    gait_phase = _frozen([msg.gait_phase], "gait_phase", length=1)
    command = _frozen(msg.command, "command", length=3)
    _require_finite("LocomotionState", "joint_targets", joint_targets)
    _require_finite("LocomotionState", "gait_phase", gait_phase, ("gait_phase",))
    _require_finite("LocomotionState", "command", command, ("vx", "vy", "yaw_rate"))
    return LocomotionStateSample(
        stamp_ns=stamp_ns(msg.header),
        joint_targets=joint_targets,
        gait_phase=float(gait_phase[0]),
        command=command,
    )


def decode_ground_truth(msg: Any) -> GroundTruthSample:
    """Decode travdata_msgs/GroundTruth (definition in travdata.io.logs.msgs); raises `DecodeError` for a NaN or
    infinite friction."""
    friction = _frozen([msg.friction], "friction", length=1)
    _require_finite("GroundTruth", "friction", friction, ("friction",))
    return GroundTruthSample(
        stamp_ns=stamp_ns(msg.header),
        friction=float(friction[0]),
        on_pool=bool(msg.on_pool),
        collision=bool(msg.collision),
        goals_reached=int(msg.goals_reached),
    )


__all__ = ["decode_ground_truth", "decode_imu", "decode_joint_state", "decode_locomotion_state"]
