"""Proprioception and travdata's own messages: sensor_msgs/Imu, sensor_msgs/JointState,
travdata_msgs/LocomotionState and travdata_msgs/GroundTruth."""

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


def _provided(vector: np.ndarray, covariance: Any) -> np.ndarray:
    """NaN out a vector whose covariance[0] is -1, ROS's mark for "not provided"."""
    if len(covariance) and float(covariance[0]) == -1.0:
        vector = np.full(vector.shape, np.nan)
        vector.flags.writeable = False
    return vector


def decode_imu(msg: Any) -> ImuSample:
    """Decode sensor_msgs/Imu; parts marked as not provided (covariance[0] == -1) come out NaN."""
    q = msg.orientation
    w = msg.angular_velocity
    a = msg.linear_acceleration
    return ImuSample(
        stamp_ns=stamp_ns(msg.header),
        orientation_xyzw=_provided(_frozen([q.x, q.y, q.z, q.w], "orientation"), msg.orientation_covariance),
        angular_velocity=_provided(_frozen([w.x, w.y, w.z], "angular_velocity"), msg.angular_velocity_covariance),
        linear_acceleration=_provided(
            _frozen([a.x, a.y, a.z], "linear_acceleration"), msg.linear_acceleration_covariance
        ),
    )


def decode_joint_state(msg: Any) -> JointStateSample:
    """Decode sensor_msgs/JointState; each of position, velocity, effort has one value per name or none.

    Raises `DecodeError` when an array is neither empty nor as long as `name`, as the ROS message
    definition requires.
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
    return JointStateSample(stamp_ns=stamp_ns(msg.header), names=names, **arrays)


def decode_locomotion_state(msg: Any) -> LocomotionStateSample:
    """Decode travdata_msgs/LocomotionState (definition in travdata.io.msgs)."""
    return LocomotionStateSample(
        stamp_ns=stamp_ns(msg.header),
        joint_targets=_frozen(msg.joint_targets, "joint_targets"),
        gait_phase=float(msg.gait_phase),
        command=_frozen(msg.command, "command", length=3),
    )


def decode_ground_truth(msg: Any) -> GroundTruthSample:
    """Decode travdata_msgs/GroundTruth (definition in travdata.io.msgs)."""
    return GroundTruthSample(
        stamp_ns=stamp_ns(msg.header),
        friction=float(msg.friction),
        on_pool=bool(msg.on_pool),
        collision=bool(msg.collision),
        goals_reached=int(msg.goals_reached),
    )


__all__ = ["decode_ground_truth", "decode_imu", "decode_joint_state", "decode_locomotion_state"]
