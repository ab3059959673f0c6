"""A synthetic Go1-like log whose every signal is a known function of time.

Used by the README's quick start, by the converter's tests (values are checked at known timestamps) and by
bench/convert.py. Signals are linear in time where the converter interpolates, so interpolation is exact,
and piecewise constant where it holds the last value.
"""

from __future__ import annotations

import io
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from travdata.errors import ConfigError
from travdata.io.decode import encode_compressed_depth
from travdata.io.logs.log_writer import LogWriter
from travdata.io.logs.msgs import GROUND_TRUTH_TYPE, LOCOMOTION_STATE_TYPE

T0_NS = 1_700_000_000_000_000_000
"""Stamp of the first message: a plausible wall-clock time, as on a real robot."""
LOG_LATENCY_NS = 2_000_000
"""Log time = header stamp + this, as a recorder on the robot would see."""
N_JOINTS = 12
DEPTH_ENCODINGS = ("16UC1", "32FC1")
"""Raw depth encodings the sample log can write: millimetres as uint16, metres as float32."""
JOINT_NAMES = tuple(f"{leg}_{part}_joint" for leg in ("FR", "FL", "RR", "RL") for part in ("hip", "thigh", "calf"))


@dataclass(frozen=True)
class SampleLogSpec:
    """Shape of the synthetic log."""

    duration_s: float = 4.0
    width: int = 64
    height: int = 48
    camera_hz: float = 15.0
    odom_hz: float = 50.0
    imu_hz: float = 200.0
    cmd_hz: float = 5.0
    gap_start_s: float | None = None
    """If set, no message at all is written in [gap_start_s, gap_start_s + gap_length_s)."""
    gap_length_s: float = 2.0
    compressed_images: bool = False
    """Publish /camera/color/image_raw/compressed (jpeg) and .../compressedDepth (png) instead of raw images."""
    depth_encoding: str = "16UC1"
    """'16UC1' (millimetres) or '32FC1' (metres) for raw depth images."""

    def __post_init__(self) -> None:
        problems = []
        for name in ("duration_s", "camera_hz", "odom_hz", "imu_hz", "cmd_hz", "gap_length_s"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                problems.append(f"{name} must be a finite number > 0, not {value!r}")
        for name in ("width", "height"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                problems.append(f"{name} must be a whole number of pixels >= 1, not {value!r}")
        if self.gap_start_s is not None and not (math.isfinite(self.gap_start_s) and self.gap_start_s >= 0):
            problems.append(f"gap_start_s must be a finite number >= 0 or None, not {self.gap_start_s!r}")
        if self.depth_encoding not in DEPTH_ENCODINGS:
            problems.append(f"depth_encoding must be one of {', '.join(DEPTH_ENCODINGS)}, not {self.depth_encoding!r}")
        if problems:
            raise ConfigError(f"sample log: {'; '.join(problems)}")


# Known signals, t in seconds since the first stamp.
def odom_pose(t: np.ndarray) -> np.ndarray:
    """(N, 3) x, y, yaw."""
    t = np.asarray(t, dtype=np.float64)
    return np.stack([0.3 * t, 0.1 * t - 0.5, 0.05 * t], axis=-1)


def odom_twist(t: np.ndarray) -> np.ndarray:
    """(N, 3) body vx, vy, yaw rate."""
    t = np.asarray(t, dtype=np.float64)
    return np.stack([0.2 + 0.02 * t, 0.05 - 0.01 * t, 0.1 + 0.01 * t], axis=-1)


def command(t: np.ndarray, cmd_hz: float = 5.0) -> np.ndarray:
    """(N, 3) commanded vx, vy, yaw rate: constant between /cmd_vel messages (index k = floor(t * hz))."""
    k = np.floor(np.asarray(t, dtype=np.float64) * cmd_hz + 1e-9)
    return np.stack([0.3 + 0.01 * k, -0.1 + 0.005 * k, 0.2 - 0.01 * k], axis=-1)


def gyro(t: np.ndarray) -> np.ndarray:
    """(N, 3) IMU angular velocity."""
    t = np.asarray(t, dtype=np.float64)
    return np.stack([0.01 * t, -0.02 * t, 0.1 + 0.01 * t], axis=-1)


def joint_position(t: np.ndarray) -> np.ndarray:
    """(N, 12) joint angles."""
    t = np.asarray(t, dtype=np.float64)
    return 0.1 * np.arange(N_JOINTS) + 0.01 * t[..., None]


def goal(t: np.ndarray, duration_s: float) -> np.ndarray:
    """(N, 2) goal in the odometry frame; switches halfway."""
    t = np.asarray(t, dtype=np.float64)
    first = t < duration_s / 2
    return np.where(first[..., None], np.array([5.0, 2.0]), np.array([-3.0, 1.0]))


def color_image(k: int, height: int, width: int) -> np.ndarray:
    """(H, W, 3) uint8 frame k: smooth gradients shifted by k, codec-friendly."""
    yy, xx = np.mgrid[0:height, 0:width]
    r = (xx * 255 // max(width - 1, 1) + 7 * k) % 256
    g = (yy * 255 // max(height - 1, 1)) % 256
    b = np.full_like(xx, (40 + 11 * k) % 256)
    return np.stack([r, g, b], axis=-1).astype(np.uint8)


def depth_image_mm(k: int, height: int, width: int) -> np.ndarray:
    """(H, W) uint16 millimetres for frame k; the top-left 4x4 block is 0 (invalid)."""
    yy, xx = np.mgrid[0:height, 0:width]
    depth = 1000 + 10 * k + 5 * xx + 3 * yy
    depth[:4, :4] = 0
    return depth.astype(np.uint16)


def _times(duration_s: float, hz: float, spec: SampleLogSpec) -> np.ndarray:
    t = np.arange(0.0, duration_s, 1.0 / hz)
    if spec.gap_start_s is not None:
        t = t[(t < spec.gap_start_s) | (t >= spec.gap_start_s + spec.gap_length_s)]
    return t


def _yaw_quat(yaw: float) -> tuple[float, float, float, float]:
    return 0.0, 0.0, float(np.sin(yaw / 2)), float(np.cos(yaw / 2))


MessageEdit = Callable[[str, int, Any], Any]
"""(topic, log_time_ns, message) -> message to write instead, or None to drop it."""


def write_sample_log(path: Path, fmt: str = "mcap", spec: SampleLogSpec | None = None,
                     compression: str | None = None, edit: MessageEdit | None = None,
                     rename: Mapping[str, str] | None = None) -> Path:
    """Write the synthetic log to `path` in `fmt` (see travdata.io.logs.log_writer.LOG_FORMATS); returns the path.

    `edit` sees every message before it is written and may replace or drop it: the way tests and demos
    inject faults (NaN odometry, a wrong-sized image, stamps that run backwards) into an otherwise known log.
    `rename` maps the go1 topic names to others, as another robot would publish them.
    """
    spec = spec or SampleLogSpec()
    events: list[tuple[float, int, str]] = []
    for name, hz in (("camera", spec.camera_hz), ("odom", spec.odom_hz), ("imu", spec.imu_hz),
                     ("cmd", spec.cmd_hz), ("joints", spec.odom_hz), ("loco", spec.odom_hz),
                     ("gt", spec.odom_hz), ("goal", 1.0)):
        for i, t in enumerate(_times(spec.duration_s, hz, spec)):
            events.append((float(t), i, name))
    events.sort(key=lambda e: (e[0], e[2]))
    with LogWriter(path, fmt, compression=compression) as writer:
        if edit is not None or rename:
            writer = _EditingWriter(writer, edit or (lambda topic, t, msg: msg), rename or {})
        for t, i, name in events:
            _write_event(writer, spec, name, t, i)
    return path


class _EditingWriter:
    """A LogWriter front that passes each message through an edit function first."""

    def __init__(self, writer: LogWriter, edit: MessageEdit, rename: Mapping[str, str]) -> None:
        self._writer, self._edit, self._rename = writer, edit, rename
        self.typestore, self.header = writer.typestore, writer.header

    def write(self, topic: str, msgtype: str, log_time_ns: int, message: Any) -> None:
        edited = self._edit(topic, log_time_ns, message)
        if edited is not None:
            self._writer.write(self._rename.get(topic, topic), msgtype, log_time_ns, edited)


def _write_event(w: LogWriter, spec: SampleLogSpec, name: str, t: float, i: int) -> None:
    stamp_ns = T0_NS + round(t * 1e9)
    log_ns = stamp_ns + LOG_LATENCY_NS
    ts = w.typestore.types
    if name == "camera":
        k = round(t * spec.camera_hz)
        _write_camera(w, spec, k, stamp_ns, log_ns)
    elif name == "odom":
        x, y, yaw = odom_pose(np.array([t]))[0]
        vx, vy, wz = odom_twist(np.array([t]))[0]
        qx, qy, qz, qw = _yaw_quat(yaw)
        pose = ts["geometry_msgs/msg/PoseWithCovariance"](
            pose=ts["geometry_msgs/msg/Pose"](
                position=ts["geometry_msgs/msg/Point"](x=x, y=y, z=0.3),
                orientation=ts["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
            ),
            covariance=np.zeros(36),
        )
        twist = ts["geometry_msgs/msg/TwistWithCovariance"](
            twist=_twist(ts, vx, vy, wz), covariance=np.zeros(36)
        )
        msg = ts["nav_msgs/msg/Odometry"](header=w.header(stamp_ns, "odom"), child_frame_id="base", pose=pose,
                                          twist=twist)
        w.write("/odom", "nav_msgs/msg/Odometry", log_ns, msg)
    elif name == "cmd":
        vx, vy, wz = command(np.array([t]), spec.cmd_hz)[0]
        w.write("/cmd_vel", "geometry_msgs/msg/Twist", log_ns, _twist(ts, vx, vy, wz))
    elif name == "imu":
        gx, gy, gz = gyro(np.array([t]))[0]
        qx, qy, qz, qw = _yaw_quat(float(odom_pose(np.array([t]))[0, 2]))
        msg = ts["sensor_msgs/msg/Imu"](
            header=w.header(stamp_ns, "imu"),
            orientation=ts["geometry_msgs/msg/Quaternion"](x=qx, y=qy, z=qz, w=qw),
            orientation_covariance=np.zeros(9),
            angular_velocity=ts["geometry_msgs/msg/Vector3"](x=gx, y=gy, z=gz),
            angular_velocity_covariance=np.zeros(9),
            linear_acceleration=ts["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=9.81),
            linear_acceleration_covariance=np.zeros(9),
        )
        w.write("/imu/data", "sensor_msgs/msg/Imu", log_ns, msg)
    elif name == "joints":
        pos = joint_position(np.array([t]))[0]
        msg = ts["sensor_msgs/msg/JointState"](
            header=w.header(stamp_ns, "base"), name=list(JOINT_NAMES), position=pos,
            velocity=np.full(N_JOINTS, 0.01), effort=np.zeros(N_JOINTS),
        )
        w.write("/joint_states", "sensor_msgs/msg/JointState", log_ns, msg)
    elif name == "loco":
        msg = ts[LOCOMOTION_STATE_TYPE](
            header=w.header(stamp_ns, "base"),
            joint_targets=joint_position(np.array([t]))[0].astype(np.float32),
            gait_phase=np.float32((t / 0.4) % 1.0),
            command=command(np.array([t]), spec.cmd_hz)[0].astype(np.float32),
        )
        w.write("/locomotion/state", LOCOMOTION_STATE_TYPE, log_ns, msg)
    elif name == "gt":
        msg = ts[GROUND_TRUTH_TYPE](header=w.header(stamp_ns, "odom"), friction=np.float32(0.8),
                                    on_pool=bool(int(t) % 2), collision=False, goals_reached=int(t // 2))
        w.write("/ground_truth", GROUND_TRUTH_TYPE, log_ns, msg)
    elif name == "goal":
        gx, gy = goal(np.array([t]), spec.duration_s)[0]
        msg = ts["geometry_msgs/msg/PoseStamped"](
            header=w.header(stamp_ns, "odom"),
            pose=ts["geometry_msgs/msg/Pose"](
                position=ts["geometry_msgs/msg/Point"](x=gx, y=gy, z=0.0),
                orientation=ts["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            ),
        )
        w.write("/goal_pose", "geometry_msgs/msg/PoseStamped", log_ns, msg)


def _twist(ts: dict, vx: float, vy: float, wz: float):
    v3 = ts["geometry_msgs/msg/Vector3"]
    return ts["geometry_msgs/msg/Twist"](linear=v3(x=vx, y=vy, z=0.0), angular=v3(x=0.0, y=0.0, z=wz))


def _write_camera(w: LogWriter, spec: SampleLogSpec, k: int, stamp_ns: int, log_ns: int) -> None:
    ts = w.typestore.types
    rgb = color_image(k, spec.height, spec.width)
    depth_mm = depth_image_mm(k, spec.height, spec.width)
    if spec.compressed_images:
        jpeg = io.BytesIO()
        Image.fromarray(rgb).save(jpeg, format="JPEG", quality=95)
        cimg = ts["sensor_msgs/msg/CompressedImage"](header=w.header(stamp_ns, "camera"), format="jpeg",
                                                     data=np.frombuffer(jpeg.getvalue(), np.uint8))
        w.write("/camera/color/image_raw/compressed", "sensor_msgs/msg/CompressedImage", log_ns, cimg)
        depth_format, depth_data = encode_compressed_depth(depth_mm, "png")
        dimg = ts["sensor_msgs/msg/CompressedImage"](
            header=w.header(stamp_ns, "camera"), format=depth_format,
            data=np.frombuffer(depth_data, np.uint8),
        )
        w.write("/camera/depth/image_rect_raw/compressedDepth", "sensor_msgs/msg/CompressedImage", log_ns, dimg)
        return
    img = ts["sensor_msgs/msg/Image"](header=w.header(stamp_ns, "camera"), height=spec.height, width=spec.width,
                                      encoding="rgb8", is_bigendian=0, step=spec.width * 3,
                                      data=rgb.reshape(-1))
    w.write("/camera/color/image_raw", "sensor_msgs/msg/Image", log_ns, img)
    if spec.depth_encoding == "32FC1":
        depth_m = depth_mm.astype(np.float32) / 1000.0
        depth_m[depth_mm == 0] = np.nan
        data, step = depth_m.view(np.uint8).reshape(-1), spec.width * 4
    else:
        data, step = depth_mm.view(np.uint8).reshape(-1), spec.width * 2
    dimg = ts["sensor_msgs/msg/Image"](header=w.header(stamp_ns, "camera"), height=spec.height, width=spec.width,
                                       encoding=spec.depth_encoding, is_bigendian=0, step=step, data=data)
    w.write("/camera/depth/image_rect_raw", "sensor_msgs/msg/Image", log_ns, dimg)


__all__ = [
    "DEPTH_ENCODINGS",
    "JOINT_NAMES",
    "LOG_LATENCY_NS",
    "T0_NS",
    "MessageEdit",
    "SampleLogSpec",
    "color_image",
    "command",
    "depth_image_mm",
    "goal",
    "gyro",
    "joint_position",
    "odom_pose",
    "odom_twist",
    "write_sample_log",
]
