"""sensor_msgs/Image: the raw pixel buffer, with its row padding (`step`) and byte order, as numpy arrays."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from travdata.io.decode.buffers import as_uint8
from travdata.io.decode.errors import DecodeError


@dataclass(frozen=True)
class PixelFormat:
    """How one `sensor_msgs/Image` encoding lays out a pixel."""

    channels: int
    """Values per pixel."""
    dtype: str
    """numpy dtype of one value, without byte order ("u1", "u2", "f4")."""
    order: str
    """Channel order: "rgb", "bgr", "rgba", "bgra", "mono" or "depth"."""

    @property
    def bytes_per_pixel(self) -> int:
        """Bytes one pixel takes in the data buffer."""
        return self.channels * np.dtype(self.dtype).itemsize


RAW_ENCODINGS: dict[str, PixelFormat] = {
    "rgb8": PixelFormat(3, "u1", "rgb"),
    "bgr8": PixelFormat(3, "u1", "bgr"),
    "rgba8": PixelFormat(4, "u1", "rgba"),
    "bgra8": PixelFormat(4, "u1", "bgra"),
    "mono8": PixelFormat(1, "u1", "mono"),
    "mono16": PixelFormat(1, "u2", "mono"),
    "16UC1": PixelFormat(1, "u2", "depth"),
    "32FC1": PixelFormat(1, "f4", "depth"),
}
"""The `sensor_msgs/Image` encodings travdata decodes, by their ROS name."""

COLOR_ENCODINGS = ("rgb8", "bgr8", "rgba8", "bgra8", "mono8", "mono16")
"""Raw encodings `decode_color` accepts (mono becomes grey RGB)."""

DEPTH_ENCODINGS = ("16UC1", "mono16", "32FC1")
"""Raw encodings `decode_depth_m` accepts: 16-bit as millimetres, 32FC1 as metres."""


def pixel_format(encoding: str) -> PixelFormat:
    """Return the layout of a raw encoding; raise `DecodeError` naming the supported ones if unknown."""
    try:
        return RAW_ENCODINGS[encoding]
    except KeyError:
        raise DecodeError(f"unknown image encoding {encoding!r}; supported: {', '.join(RAW_ENCODINGS)}") from None


def image_pixels(msg: Any) -> np.ndarray:
    """Return a sensor_msgs/Image's pixels as an (H, W, C) array in the encoding's own channel order.

    Row padding (`step` larger than width times pixel size) is dropped and big-endian data
    (`is_bigendian`) is read as such; the values come out in native byte order. The result may be a
    read-only view of the message buffer. Raises `DecodeError` for an unknown encoding, an empty image,
    a `step` shorter than a row, or a data size that is not `step * height`.
    """
    encoding = str(msg.encoding)
    fmt = pixel_format(encoding)
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    data = as_uint8(msg.data)
    if height <= 0 or width <= 0:
        raise DecodeError(f"{encoding} image is empty: {width}x{height} pixels")
    row_bytes = width * fmt.bytes_per_pixel
    if step < row_bytes:
        raise DecodeError(
            f"{encoding} image {width}x{height}: step {step} is shorter than a row "
            f"({width} px * {fmt.bytes_per_pixel} B = {row_bytes} B)"
        )
    if data.size != step * height:
        raise DecodeError(
            f"{encoding} image {width}x{height}, step {step}: expected {step * height} bytes of data "
            f"(step * height), found {data.size}"
        )
    rows = data.reshape(height, step)[:, :row_bytes]
    itemsize = np.dtype(fmt.dtype).itemsize
    if itemsize == 1:
        values = rows
    else:
        byte_order = ">" if int(msg.is_bigendian) else "<"
        if rows.ctypes.data % itemsize or rows.strides[0] % itemsize:
            # Deserialisers hand out views at any byte offset; unaligned views are several times slower.
            rows = rows.copy()
        values = rows.view(np.dtype(byte_order + fmt.dtype))
    return values.reshape(height, width, fmt.channels)


__all__ = [
    "COLOR_ENCODINGS",
    "DEPTH_ENCODINGS",
    "RAW_ENCODINGS",
    "PixelFormat",
    "image_pixels",
    "pixel_format",
]
