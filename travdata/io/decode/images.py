"""Colour and depth images from sensor_msgs/Image or sensor_msgs/CompressedImage messages.

`decode_color` gives (H, W, 3) uint8 RGB, `decode_depth_m` gives (H, W) float32 metres with NaN where
the sensor has no depth; both return fresh, writable arrays that do not share the message's memory.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from travdata.io.decode.buffers import as_bytes
from travdata.io.decode.compressed_depth import decode_compressed_depth_m, is_compressed_depth
from travdata.io.decode.errors import DecodeError
from travdata.io.decode.image_files import (
    PNG_SIGNATURE,
    decode_rgb_file,
    decode_u16_png,
    sniff_format,
)
from travdata.io.decode.raw_image import COLOR_ENCODINGS, DEPTH_ENCODINGS, image_pixels, pixel_format

_MM_TO_M = np.float32(0.001)


def is_compressed(msg: Any) -> bool:
    """Whether an image message is a CompressedImage (it has `format`) rather than a raw Image."""
    return hasattr(msg, "format") and not hasattr(msg, "encoding")


_CHANNELS = {"rgb": [0, 1, 2], "rgba": [0, 1, 2], "bgr": [2, 1, 0], "bgra": [2, 1, 0], "mono": [0, 0, 0]}
"""Source channel of each RGB output channel, per channel order.

`np.stack` of the channel planes is the fastest way found to a C-contiguous reordered copy (about 4x
faster than a reversed-stride copy; fancy indexing gives a planar layout that costs as much to fix).
"""


def _color_from_raw(msg: Any) -> np.ndarray:
    encoding = str(msg.encoding)
    fmt = pixel_format(encoding)
    if encoding not in COLOR_ENCODINGS:
        raise DecodeError(
            f"image encoding {encoding!r} is not a colour encoding; supported: {', '.join(COLOR_ENCODINGS)}"
        )
    pixels = image_pixels(msg)
    if fmt.dtype == "u2":  # mono16: keep the top byte
        pixels = (pixels >> 8).astype(np.uint8)
    if fmt.order == "rgb" and pixels.flags.c_contiguous:
        return pixels.copy()
    return np.stack([pixels[:, :, channel] for channel in _CHANNELS[fmt.order]], axis=2)


def decode_color(msg: Any) -> np.ndarray:
    """Decode a colour image message into an (H, W, 3) uint8 RGB array.

    Accepts sensor_msgs/Image in rgb8, bgr8, rgba8, bgra8 (alpha dropped), mono8 and mono16 (grey, top
    8 bits), and sensor_msgs/CompressedImage holding JPEG or PNG (recognised from the payload itself, so
    any `format` string such as "bgr8; jpeg compressed bgr8" works). Raises `DecodeError` for depth
    encodings, unknown encodings, size mismatches and corrupt payloads.
    """
    if not is_compressed(msg):
        return _color_from_raw(msg)
    format_string = str(msg.format)
    if is_compressed_depth(format_string):
        raise DecodeError(f"CompressedImage format {format_string!r} is depth, not a colour image")
    payload = as_bytes(msg.data)
    kind = sniff_format(payload)
    if kind is None:
        raise DecodeError(
            f"CompressedImage (format {format_string!r}, {len(payload)} bytes) is neither JPEG nor PNG: "
            f"starts with {payload[:8]!r}"
        )
    return decode_rgb_file(payload, f"{kind} CompressedImage")


def _depth_from_raw(msg: Any) -> np.ndarray:
    encoding = str(msg.encoding)
    pixel_format(encoding)
    if encoding not in DEPTH_ENCODINGS:
        raise DecodeError(
            f"image encoding {encoding!r} is not a depth encoding; supported: {', '.join(DEPTH_ENCODINGS)}"
        )
    pixels = image_pixels(msg)[:, :, 0]
    if pixels.dtype.kind == "u":
        depth = pixels.astype(np.float32) * _MM_TO_M
        depth[pixels == 0] = np.nan
        return depth
    depth = pixels.astype(np.float32)  # always a copy: native byte order, not the message's memory
    depth[~(np.isfinite(depth) & (depth > 0))] = np.nan
    return depth


def decode_depth_m(msg: Any) -> np.ndarray:
    """Decode a depth image message into an (H, W) float32 array in metres, NaN where invalid.

    Accepts sensor_msgs/Image 16UC1 or mono16 (millimetres) and 32FC1 (metres); CompressedImage in the
    compressedDepth transport (png or rvl, 16UC1 or 32FC1 inverse depth); and a plain 16-bit PNG
    CompressedImage (millimetres). Zero, non-positive, NaN and infinite depths become NaN. Raises
    `DecodeError` for colour or unknown encodings, size mismatches and corrupt payloads.
    """
    if not is_compressed(msg):
        return _depth_from_raw(msg)
    format_string = str(msg.format)
    if is_compressed_depth(format_string):
        return decode_compressed_depth_m(format_string, msg.data)
    payload = as_bytes(msg.data)
    if payload[12:20] == PNG_SIGNATURE:  # a compressedDepth header, but no marker in `format`
        encoding = "32FC1" if "32FC1" in format_string else "16UC1"
        return decode_compressed_depth_m(f"{encoding}; compressedDepth png", payload)
    if sniff_format(payload) != "png":
        raise DecodeError(
            f"CompressedImage format {format_string!r} is not a depth format: expected compressedDepth "
            "or a 16-bit PNG in millimetres (lossy JPEG cannot carry depth)"
        )
    stored = decode_u16_png(payload, "16-bit PNG depth CompressedImage")
    depth = stored.astype(np.float32) * _MM_TO_M
    depth[stored == 0] = np.nan
    return depth


__all__ = ["decode_color", "decode_depth_m", "is_compressed"]
