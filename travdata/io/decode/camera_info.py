"""sensor_msgs/CameraInfo: a camera's size, distortion model and calibration matrices.

ROS1 spells the matrices D, K, R, P and ROS2 d, k, r, p; both come out as the same record. K (3x3) and
P (3x4) are row-major and must be finite; D has as many coefficients as the distortion model needs (any
length, plumb_bob has 5).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from travdata.io.decode.errors import DecodeError
from travdata.io.decode.stamps import stamp_ns


@dataclass(frozen=True)
class CameraInfoSample:
    """One CameraInfo message; matrices as tuples of floats (comparable, JSON-ready)."""

    stamp_ns: int
    frame_id: str
    width: int
    height: int
    distortion_model: str
    K: tuple[float, ...]
    """Intrinsic matrix, 9 values row-major: fx, 0, cx, 0, fy, cy, 0, 0, 1 (pixels)."""
    D: tuple[float, ...]
    """Distortion coefficients of `distortion_model` (plumb_bob: k1, k2, t1, t2, k3)."""
    P: tuple[float, ...]
    """Projection matrix, 12 values row-major (3x4)."""

    def calibration(self) -> tuple:
        """What must stay the same within one log: size, distortion model, K, D and P."""
        return self.width, self.height, self.distortion_model, self.K, self.D, self.P

    def to_dict(self) -> dict[str, Any]:
        """The form stored in the dataset's metadata (no stamp)."""
        return {"frame_id": self.frame_id, "width": self.width, "height": self.height,
                "distortion_model": self.distortion_model, "K": list(self.K), "D": list(self.D), "P": list(self.P)}


def _matrix(msg: Any, name: str, length: int | None) -> tuple[float, ...]:
    values = getattr(msg, name, None)
    if values is None:
        values = getattr(msg, name.lower(), None)
    if values is None:
        raise DecodeError(f"CameraInfo has no field {name} (ROS1) or {name.lower()} (ROS2)")
    try:
        array = np.array(values, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise DecodeError(f"CameraInfo {name} is not numeric: {exc}") from exc
    if length is not None and array.size != length:
        raise DecodeError(f"CameraInfo {name} has {array.size} values, expected {length}")
    if not np.isfinite(array).all():
        raise DecodeError(f"CameraInfo {name} has non-finite values: {array.tolist()}")
    return tuple(float(v) for v in array)


def decode_camera_info(msg: Any) -> CameraInfoSample:
    """sensor_msgs/CameraInfo (ROS1 or ROS2 spelling) -> CameraInfoSample; DecodeError when K or P is malformed
    or the size is not positive."""
    width, height = int(msg.width), int(msg.height)
    if width <= 0 or height <= 0:
        raise DecodeError(f"CameraInfo size is {width}x{height}; a calibrated camera has a positive size")
    return CameraInfoSample(
        stamp_ns=stamp_ns(msg.header),
        frame_id=str(msg.header.frame_id),
        width=width,
        height=height,
        distortion_model=str(msg.distortion_model),
        K=_matrix(msg, "K", 9),
        D=_matrix(msg, "D", None),
        P=_matrix(msg, "P", 12),
    )


__all__ = ["CameraInfoSample", "decode_camera_info"]
