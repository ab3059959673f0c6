"""Decoders reject NaN and infinite values, except where a documented "not provided" policy applies."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from rosbags.typesys import Stores, get_types_from_msg, get_typestore

from travdata.io.decode import (
    DecodeError,
    decode_ground_truth,
    decode_imu,
    decode_joint_state,
    decode_locomotion_state,
    decode_point_goal,
    decode_pose_goal,
    decode_twist,
    decode_twist_stamped,
)
from travdata.io.logs.msgs import CUSTOM_MSG_DEFINITIONS, GROUND_TRUTH_TYPE, LOCOMOTION_STATE_TYPE

TS = get_typestore(Stores.ROS2_HUMBLE)
for _name, _text in CUSTOM_MSG_DEFINITIONS.items():
    TS.register(get_types_from_msg(_text, _name))
T = TS.types
HEADER = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=3, nanosec=5), frame_id="odom")
NONFINITE = [math.nan, math.inf, -math.inf]


def vec(x: float = 0.0, y: float = 0.0, z: float = 0.0) -> Any:
    return T["geometry_msgs/msg/Vector3"](x=x, y=y, z=z)


def imu(q: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0), gyro: tuple[float, ...] = (0.1, 0.2, 0.3),
        accel: tuple[float, ...] = (0.0, 0.0, 9.8), cov0: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> Any:
    def cov(first: float) -> np.ndarray:
        return np.r_[first, np.zeros(8)]

    return T["sensor_msgs/msg/Imu"](
        header=HEADER,
        orientation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]),
        orientation_covariance=cov(cov0[0]),
        angular_velocity=vec(*gyro),
        angular_velocity_covariance=cov(cov0[1]),
        linear_acceleration=vec(*accel),
        linear_acceleration_covariance=cov(cov0[2]),
    )


def joints(position: list[float], velocity: list[float], effort: list[float] | None = None) -> Any:
    return T["sensor_msgs/msg/JointState"](
        header=HEADER, name=["hip", "knee", "ankle"], position=np.asarray(position, float),
        velocity=np.asarray(velocity, float), effort=np.asarray(effort if effort is not None else [], float),
    )


@pytest.mark.parametrize("value", NONFINITE)
@pytest.mark.parametrize(
    ("build", "match"),
    [
        (lambda v: imu(q=(0.0, 0.0, v, 1.0)), r"Imu orientation has non-finite values: z="),
        (lambda v: imu(gyro=(0.1, v, 0.3)), r"Imu angular_velocity has non-finite values: y="),
        (lambda v: imu(accel=(v, 0.0, 9.8)), r"Imu linear_acceleration has non-finite values: x="),
    ],
    ids=["orientation", "angular_velocity", "linear_acceleration"],
)
def test_imu_nonfinite_value_raises(build: Callable[[float], Any], match: str, value: float) -> None:
    with pytest.raises(DecodeError, match=match):
        decode_imu(build(value))


def test_imu_part_marked_not_provided_is_nan_whatever_its_values() -> None:
    sample = decode_imu(imu(gyro=(math.nan, math.inf, 0.0), cov0=(0.0, -1.0, 0.0)))
    assert np.isnan(sample.angular_velocity).all()
    np.testing.assert_array_equal(sample.orientation_xyzw, [0.0, 0.0, 0.0, 1.0])


def test_imu_all_zero_orientation_counts_as_not_provided() -> None:
    sample = decode_imu(imu(q=(0.0, 0.0, 0.0, 0.0)))
    assert np.isnan(sample.orientation_xyzw).all()
    np.testing.assert_array_equal(sample.angular_velocity, [0.1, 0.2, 0.3])


@pytest.mark.parametrize("value", NONFINITE)
def test_joint_position_nonfinite_raises_naming_the_joint(value: float) -> None:
    with pytest.raises(DecodeError, match=r"JointState position has non-finite values: knee="):
        decode_joint_state(joints([0.1, value, 0.3], [0.0, 0.0, 0.0]))


@pytest.mark.parametrize("velocity", [[0.1, math.nan, 0.3], [0.1, math.inf, 0.3], [math.inf, math.inf, math.inf]],
                         ids=["one-nan", "one-inf", "all-inf"])
def test_joint_velocity_partly_nan_or_infinite_raises(velocity: list[float]) -> None:
    with pytest.raises(DecodeError, match=r"JointState velocity has non-finite values"):
        decode_joint_state(joints([0.1, 0.2, 0.3], velocity))


def test_joint_velocity_all_nan_counts_as_not_published() -> None:
    sample = decode_joint_state(joints([0.1, 0.2, 0.3], [math.nan] * 3))
    assert sample.velocity.shape == (0,)
    np.testing.assert_array_equal(sample.position, [0.1, 0.2, 0.3])


def test_joint_effort_is_returned_as_recorded() -> None:
    sample = decode_joint_state(joints([0.1, 0.2, 0.3], [0.0, 0.0, 0.0], [math.nan, 1.0, math.inf]))
    assert np.isnan(sample.effort[0]) and sample.effort[1] == 1.0 and np.isinf(sample.effort[2])


def _twist(v: float) -> Any:
    return T["geometry_msgs/msg/Twist"](linear=vec(0.3, 0.0), angular=vec(z=v))


def _point(v: float) -> Any:
    return T["geometry_msgs/msg/PointStamped"](header=HEADER, point=T["geometry_msgs/msg/Point"](x=v, y=1.0, z=0.0))


def _pose(v: float) -> Any:
    pose = T["geometry_msgs/msg/Pose"](position=T["geometry_msgs/msg/Point"](x=1.0, y=v, z=0.0),
                                       orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0))
    return T["geometry_msgs/msg/PoseStamped"](header=HEADER, pose=pose)


def _loco(joint: float = 0.1, phase: float = 0.5, command: float = 0.2) -> Any:
    return T[LOCOMOTION_STATE_TYPE](header=HEADER, joint_targets=np.array([0.1, joint], np.float32),
                                    gait_phase=np.float32(phase), command=np.array([command, 0.0, 0.0], np.float32))


@pytest.mark.parametrize("value", NONFINITE)
@pytest.mark.parametrize(
    ("decode", "build", "match"),
    [
        (decode_twist, _twist, r"Twist has non-finite values: yaw_rate="),
        (decode_twist_stamped, lambda v: T["geometry_msgs/msg/TwistStamped"](header=HEADER, twist=_twist(v)),
         r"TwistStamped has non-finite values: yaw_rate="),
        (decode_point_goal, _point, r"PointStamped goal has non-finite values: x="),
        (decode_pose_goal, _pose, r"PoseStamped goal has non-finite values: y="),
        (decode_locomotion_state, lambda v: _loco(joint=v), r"LocomotionState joint_targets has non-finite values: 1="),
        (decode_locomotion_state, lambda v: _loco(phase=v), r"LocomotionState gait_phase has non-finite values"),
        (decode_locomotion_state, lambda v: _loco(command=v), r"LocomotionState command has non-finite values: vx="),
        (decode_ground_truth,
         lambda v: T[GROUND_TRUTH_TYPE](header=HEADER, friction=np.float32(v), on_pool=False, collision=False,
                                        goals_reached=0),
         r"GroundTruth friction has non-finite values"),
    ],
    ids=["twist", "twist-stamped", "point-goal", "pose-goal", "loco-joint", "loco-phase", "loco-command",
         "ground-truth"],
)
def test_nonfinite_value_raises(decode: Callable[[Any], Any], build: Callable[[float], Any], match: str,
                                value: float) -> None:
    with pytest.raises(DecodeError, match=match):
        decode(build(value))
