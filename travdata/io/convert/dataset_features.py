"""LeRobot feature declarations for a converted log, from the roles a log provides (their features are the role
table's, travdata.io.decode.roles) and the observation.state built from them."""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np

from travdata.errors import ConfigError
from travdata.io import features as F
from travdata.io.convert.convert_plan import RolePlan
from travdata.io.decode import ROLES, camera_role

DEPTH_FORMATS = ("video", "float32")
"""video: LeRobot's depth video (12-bit, lossless HEVC over a linear range [0, max_m], metres); float32: exact
float32 metres in LeRobot's depth-image form (one raw 32-bit TIFF per frame inside the parquet), loaded like the
video as (1, H, W)."""


@dataclass(frozen=True)
class DepthStorage:
    """How depth is stored in the dataset, checked when built (ConfigError)."""

    fmt: str = "video"
    """One of DEPTH_FORMATS."""
    max_m: float = 8.19
    """Depth video range is [0, max_m] in 4095 linear steps (2 mm at 8.19 m); 0 m marks invalid pixels.
    Deeper pixels are stored as max_m and counted (LogSummary.depth_out_of_range_pixels)."""

    def __post_init__(self) -> None:
        if self.fmt not in DEPTH_FORMATS:
            raise ConfigError(f"depth format must be one of {', '.join(DEPTH_FORMATS)}, not {self.fmt!r}")
        m = self.max_m
        if isinstance(m, bool) or not isinstance(m, numbers.Real) or not math.isfinite(m) or m <= 0:
            raise ConfigError(f"depth max must be a finite number of metres above 0 (e.g. 8.19), not {m!r}")

    @property
    def step_m(self) -> float:
        """One quantisation step of the depth video, metres."""
        return self.max_m / 4095.0


MIN_VIDEO_WIDTH = 32
"""Narrowest frame LeRobot's colour codec (SVT-AV1) encodes: narrower frames kill the process (SIGFPE)."""
MIN_VIDEO_HEIGHT = 16
"""Lowest frame the depth video codec (x265) opens (it refuses 8 or 12 rows)."""


def video_size_problems(plans: dict[str, RolePlan], features: dict[str, dict]) -> list[str]:
    """One line per image role whose frames are too small for its video codec (checked before encoding)."""
    problems = []
    for plan in image_plans(plans).values():
        if features.get(plan.image.feature, {}).get("dtype") != "video":
            continue
        h, w = plan.image_shape[:2]
        if w < MIN_VIDEO_WIDTH or h < MIN_VIDEO_HEIGHT:
            problems.append(
                f"topic {plan.topic}: {w}x{h} images are too small for LeRobot's video codecs (at least "
                f"{MIN_VIDEO_WIDTH}x{MIN_VIDEO_HEIGHT})"
            )
    return problems


def image_plans(plans: dict[str, RolePlan]) -> dict[str, RolePlan]:
    """The plans of image sources (the color and depth roles, then the mapping's cameras), in plan order."""
    return {key: plan for key, plan in plans.items() if plan.image is not None}


CAMERA_INFO = "camera_info"
"""Key, in a camera feature's `info` (meta/info.json), of its intrinsics from the log's sensor_msgs/CameraInfo:
{frame_id, width, height, distortion_model, K (9, row-major), D, P (12, row-major)}. Kept there because
LeRobot's dataset tools copy features' info when they rebuild meta/ (meta/travdata.json is dropped)."""


def _image_feature(plan: RolePlan, depth: DepthStorage) -> dict:
    """One camera's feature: colour video, or depth as the depth storage says; with its intrinsics when known."""
    h, w = plan.image_shape[:2]
    names = list(ROLES[camera_role(plan.image.kind)].features[0].names)
    info: dict = {}
    if plan.image.kind == "rgb":
        feature = {"dtype": "video", "shape": (h, w, 3), "names": names}
    else:
        # float32: LeRobot's own lossless depth image, float32 metres as a raw TIFF per frame embedded in the
        # parquet. Unlike a float32 array feature it streams to disk frame by frame, and its statistics have
        # the (1, 1, 1) shape LeRobot requires of every observation.images.* feature.
        feature = {"dtype": "video" if depth.fmt == "video" else "image", "shape": (h, w, 1), "names": names}
        info["is_depth_map"] = True
    if plan.camera_info is not None:
        info[CAMERA_INFO] = plan.camera_info.to_dict()
    return {**feature, "info": info} if info else feature


def _vec(names: list[str]) -> dict:
    return {"dtype": "float32", "shape": (len(names),), "names": names}


DEPTH_IMAGE_DTYPE = "float32"
"""Pixel type of the float32 depth format's images (LeRobot writes them as 32-bit float TIFF)."""


def buffered_bytes_per_frame(features: dict[str, dict]) -> int:
    """Bytes of one frame that LeRobot's writer holds in memory until the episode is saved.

    Array features sit in its episode buffer; image features are written to files but read back whole into
    the episode's table at save time; video frames stream to the encoder and do not count.
    """
    total = 0
    for ft in features.values():
        if ft["dtype"] == "image":
            total += int(np.prod(ft["shape"])) * np.dtype(DEPTH_IMAGE_DTYPE).itemsize
        elif ft["dtype"] not in ("video", "string"):
            total += int(np.prod(ft["shape"])) * np.dtype(ft["dtype"]).itemsize
    return total


def lerobot_features(plans: dict[str, RolePlan], depth: DepthStorage) -> dict[str, dict]:
    """Feature dict for LeRobotDataset.create, covering every role present in `plans`."""
    feats: dict[str, dict] = {plan.image.feature: _image_feature(plan, depth)
                              for plan in image_plans(plans).values()}
    named = {role: plan.joint_names for role, plan in plans.items()}
    for role, spec in ROLES.items():
        if role not in plans or spec.camera_kind is not None:
            continue
        values = plans[role].stream.values  # (N, width) per feature
        for feature in spec.features:
            feats[feature.key] = _vec(feature.component_names(values[feature.key].shape[1], named))
    layout = state_layout(feats)
    if layout:
        names = [f"{source}.{name}" for source in layout for name in feats[source]["names"]]
        feats[F.STATE] = {**_vec(names), "info": {STATE_LAYOUT_INFO: {k: list(v) for k, v in layout.items()}}}
    return feats


STATE_SOURCES = (
    F.VELOCITY,
    F.IMU_ANGULAR_VELOCITY,
    F.IMU_LINEAR_ACCELERATION,
    F.IMU_ORIENTATION,
    F.JOINT_POSITION,
    F.JOINT_VELOCITY,
    F.LOCO_LAST_ACTION,
)
"""The named features observation.state concatenates, in this order, each when the dataset has it: body
velocity (3), gyro (3), accelerometer (3), IMU quaternion x, y, z, w (4), joint positions (J), joint velocities
(J), the policy's last action (A). Pose, goal and command are left out: the pose is a position in the odometry
frame, not proprioception, and the goal and command are what a policy is given or outputs."""
STATE_LAYOUT_INFO = "travdata.state_layout"
"""Key, in observation.state's feature `info` (meta/info.json), of its layout: source feature -> [start, stop).
Kept there because LeRobot's dataset tools copy the features with the data (they drop meta/travdata.json)."""


def state_layout(features: dict[str, dict]) -> dict[str, tuple[int, int]]:
    """Source feature -> [start, stop) slice of observation.state, for the STATE_SOURCES in `features`, in order.

    Empty when the dataset has none of them (no odometry, IMU, joints or last action): then no observation.state
    is written.
    """
    layout: dict[str, tuple[int, int]] = {}
    start = 0
    for source in STATE_SOURCES:
        if source in features:
            stop = start + int(features[source]["shape"][0])
            layout[source] = (start, stop)
            start = stop
    return layout


def state_vector(frame: dict[str, np.ndarray], layout: dict[str, tuple[int, int]]) -> np.ndarray:
    """(D,) float32 observation.state of one frame from its named features; non-finite entries become 0.

    Sources may say "not provided" with NaN (an IMU part marked so, a JointState without velocities): the named
    feature keeps the NaN, the state stores 0 there so LeRobot's normalisation stays finite (the conversion
    summary counts such frames per source, LogSummary.state_filled_frames).
    """
    parts = [np.asarray(frame[source], dtype=np.float32).reshape(-1) for source in layout]
    vector = np.concatenate(parts) if parts else np.zeros(0, dtype=np.float32)
    return np.where(np.isfinite(vector), vector, np.float32(0.0))


__all__ = [
    "CAMERA_INFO",
    "DEPTH_FORMATS",
    "MIN_VIDEO_HEIGHT",
    "MIN_VIDEO_WIDTH",
    "STATE_LAYOUT_INFO",
    "STATE_SOURCES",
    "DepthStorage",
    "buffered_bytes_per_frame",
    "image_plans",
    "lerobot_features",
    "state_layout",
    "state_vector",
    "video_size_problems",
]
