"""Odometry, command, goal, IMU and joint decoders on hand-built messages: values, conventions, errors."""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest
from rosbags.typesys import Stores, get_typestore

from travdata.io.decode import (
    DecodeError,
    decode_imu,
    decode_joint_state,
    decode_odometry,
    decode_twist,
    stamp_ns,
    yaw_from_quaternion,
)

TS = get_typestore(Stores.ROS2_HUMBLE)
T = TS.types
HEADER = T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=3, nanosec=5), frame_id="odom")


def odometry(
    x: float = 1.0,
    y: float = 2.0,
    q: tuple[float, ...] = (0, 0, 0, 1),
    v: tuple[float, ...] = (0.5, 0.1, 0.2),
) -> Any:
    pose = T["geometry_msgs/msg/Pose"](
        position=T["geometry_msgs/msg/Point"](x=x, y=y, z=0.0),
        orientation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3]),
    )
    twist = T["geometry_msgs/msg/Twist"](
        linear=T["geometry_msgs/msg/Vector3"](x=v[0], y=v[1], z=0.0),
        angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=v[2]),
    )
    return T["nav_msgs/msg/Odometry"](
        header=HEADER,
        child_frame_id="base",
        pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
        twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
    )


@pytest.mark.parametrize("yaw", [0.0, 0.5, -1.2, math.pi / 2, 3.0, -3.0])
def test_yaw_of_pure_yaw_quaternion(yaw: float) -> None:
    assert yaw_from_quaternion(0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2)) == pytest.approx(yaw, abs=1e-12)


def test_yaw_ignores_quaternion_scale() -> None:
    assert yaw_from_quaternion(0.0, 0.0, 3 * math.sin(0.4), 3 * math.cos(0.4)) == pytest.approx(0.8, abs=1e-12)


def test_yaw_of_rolled_and_pitched_quaternion() -> None:
    # q = yaw(0.7) * pitch(0.3) * roll(0.2): the heading must stay 0.7 (ZYX convention).
    def axis(angle: float, i: int) -> np.ndarray:
        q = np.zeros(4)
        q[i], q[3] = math.sin(angle / 2), math.cos(angle / 2)
        return q

    def mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        ax, ay, az, aw = a
        bx, by, bz, bw = b
        return np.array(
            [
                aw * bx + ax * bw + ay * bz - az * by,
                aw * by - ax * bz + ay * bw + az * bx,
                aw * bz + ax * by - ay * bx + az * bw,
                aw * bw - ax * bx - ay * by - az * bz,
            ]
        )

    q = mul(mul(axis(0.7, 2), axis(0.3, 1)), axis(0.2, 0))
    assert yaw_from_quaternion(*q) == pytest.approx(0.7, abs=1e-12)


def test_odometry_values() -> None:
    sample = decode_odometry(odometry(x=-4.0, y=6.5, q=(0, 0, math.sin(0.25), math.cos(0.25)), v=(0.3, -0.2, 0.9)))
    assert (sample.stamp_ns, sample.x, sample.y, sample.vx, sample.vy, sample.yaw_rate) == (
        3_000_000_005,
        -4.0,
        6.5,
        0.3,
        -0.2,
        0.9,
    )
    assert sample.yaw == pytest.approx(0.5, abs=1e-12)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"x": math.nan}, "position.x"),
        ({"y": math.inf}, "position.y"),
        ({"q": (0, 0, math.nan, 1)}, "orientation.z"),
        ({"v": (math.nan, 0, 0)}, "linear.x"),
        ({"v": (0, 0, -math.inf)}, "angular.z"),
    ],
)
def test_nan_in_odometry_raises_naming_the_field(kwargs: dict[str, Any], field: str) -> None:
    with pytest.raises(DecodeError, match=rf"Odometry has non-finite values: {field}="):
        decode_odometry(odometry(**kwargs))


def test_zero_quaternion_raises() -> None:
    with pytest.raises(DecodeError, match="zero or not finite"):
        decode_odometry(odometry(q=(0, 0, 0, 0)))


def test_nan_command_raises() -> None:
    twist = T["geometry_msgs/msg/Twist"](
        linear=T["geometry_msgs/msg/Vector3"](x=math.nan, y=0.0, z=0.0),
        angular=T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0),
    )
    with pytest.raises(DecodeError, match="Twist has non-finite values: vx=nan"):
        decode_twist(twist)


def _imu(orientation_cov0: float, gyro_cov0: float) -> Any:
    vec = T["geometry_msgs/msg/Vector3"]
    cov = np.zeros(9)
    return T["sensor_msgs/msg/Imu"](
        header=HEADER,
        orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=np.r_[orientation_cov0, cov[1:]],
        angular_velocity=vec(x=0.1, y=0.2, z=0.3),
        angular_velocity_covariance=np.r_[gyro_cov0, cov[1:]],
        linear_acceleration=vec(x=0.0, y=0.0, z=9.8),
        linear_acceleration_covariance=cov,
    )


def test_imu_parts_marked_not_provided_are_nan() -> None:
    sample = decode_imu(_imu(orientation_cov0=-1.0, gyro_cov0=0.0))
    assert np.isnan(sample.orientation_xyzw).all()
    np.testing.assert_array_equal(sample.angular_velocity, [0.1, 0.2, 0.3])
    np.testing.assert_array_equal(sample.linear_acceleration, [0.0, 0.0, 9.8])


def test_imu_arrays_are_read_only() -> None:
    sample = decode_imu(_imu(0.0, 0.0))
    with pytest.raises(ValueError, match="read-only"):
        sample.angular_velocity[0] = 1.0


def _joints(names: list[str], position: list[float], velocity: list[float], effort: list[float]) -> Any:
    return T["sensor_msgs/msg/JointState"](
        header=HEADER,
        name=names,
        position=np.asarray(position, float),
        velocity=np.asarray(velocity, float),
        effort=np.asarray(effort, float),
    )


def test_joint_state_all_arrays_empty() -> None:
    sample = decode_joint_state(_joints(["a", "b"], [], [], []))
    assert sample.names == ("a", "b")
    assert sample.position.shape == sample.velocity.shape == sample.effort.shape == (0,)


def test_joint_state_with_no_joints() -> None:
    sample = decode_joint_state(_joints([], [], [], []))
    assert sample.names == () and sample.position.shape == (0,)


def test_joint_state_length_mismatch_raises() -> None:
    with pytest.raises(DecodeError, match="JointState velocity has 1 values for 2 joint names"):
        decode_joint_state(_joints(["a", "b"], [1.0, 2.0], [1.0], []))


@pytest.mark.parametrize(
    ("time", "expected"),
    [
        (SimpleNamespace(sec=12, nanosec=34), 12_000_000_034),
        (SimpleNamespace(secs=12, nsecs=34), 12_000_000_034),  # genpy
        (SimpleNamespace(stamp=SimpleNamespace(secs=0, nsecs=999_999_999)), 999_999_999),
        (SimpleNamespace(stamp=SimpleNamespace(sec=2**31 - 1, nanosec=1)), (2**31 - 1) * 10**9 + 1),
    ],
    ids=["ros2-time", "genpy-time", "header-genpy", "header-max-sec"],
)
def test_stamp_ns(time: Any, expected: int) -> None:
    assert stamp_ns(time) == expected


def test_stamp_of_something_else_raises() -> None:
    with pytest.raises(DecodeError, match="neither a header nor a time"):
        stamp_ns(SimpleNamespace(seconds=1))
