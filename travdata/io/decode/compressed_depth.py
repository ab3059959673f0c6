"""image_transport's compressedDepth format: a 12-byte config header, then a PNG or RVL payload.

As written by compressed_depth_image_transport (ROS1 noetic and ROS2 alike): `format` reads
"<encoding>; compressedDepth <codec>" with codec "png" or "rvl" (older publishers write just
"<encoding>; compressedDepth", meaning png). `data` starts with a ConfigHeader (int32 format enum, then
float32 depthParam[2], native little-endian). 16UC1 images are stored as they are (millimetres). 32FC1
images are stored as quantised inverse depth q = uint16(a / depth + b), 0 for no depth, with
a = z0 * (z0 + 1) and b = 1 - a / depth_max written into depthParam; decoding gives depth = a / (q - b).
An RVL payload starts with uint32 width and height.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import numpy as np

from travdata.io.decode.buffers import as_uint8
from travdata.io.decode.errors import DecodeError
from travdata.io.decode.image_files import decode_u16_png, encode_u16_png
from travdata.io.decode.rvl import decode_rvl, encode_rvl

CONFIG_HEADER = struct.Struct("<iff")
"""ConfigHeader: int32 compression format (0 = INV_DEPTH), float32 depthParam[2]."""

INV_DEPTH = 0
"""The only compression format enum value compressed_depth_image_transport defines."""

CODECS = ("png", "rvl")


@dataclass(frozen=True)
class CompressedDepthFormat:
    """What a compressedDepth `format` string says."""

    encoding: str
    """Encoding of the original image: "16UC1" (millimetres) or "32FC1" (metres)."""
    codec: str
    """"png" or "rvl"."""


def is_compressed_depth(format_string: str) -> bool:
    """Whether a CompressedImage `format` string marks the compressedDepth transport."""
    return "compresseddepth" in format_string.lower()


def parse_format(format_string: str) -> CompressedDepthFormat:
    """Parse a compressedDepth `format` string the way compressed_depth_image_transport does."""
    encoding, sep, rest = format_string.partition(";")
    encoding = encoding.strip()
    if not sep or "compressedDepth png" in rest:
        codec = "png"
    elif "compressedDepth rvl" in rest:
        codec = "rvl"
    elif "compressedDepth" in rest and "compressedDepth " not in rest:
        codec = "png"
    else:
        raise DecodeError(
            f"unsupported compressedDepth format {format_string!r}; expected '<16UC1|32FC1>; compressedDepth <png|rvl>'"
        )
    if encoding not in ("16UC1", "mono16", "32FC1"):
        raise DecodeError(
            f"compressedDepth format {format_string!r} names encoding {encoding!r}; supported: 16UC1, mono16, 32FC1"
        )
    return CompressedDepthFormat(encoding, codec)


def _decode_payload(payload: np.ndarray, codec: str, what: str) -> np.ndarray:
    """Decode the PNG or RVL payload after the config header into an (H, W) uint16 array."""
    if codec == "png":
        return decode_u16_png(payload.tobytes(), what)
    if payload.size < 8:
        raise DecodeError(f"truncated {what}: {payload.size} bytes, the RVL size prefix alone takes 8")
    cols, rows = struct.unpack("<II", payload[:8].tobytes())
    pixels = rows * cols
    if pixels == 0 or pixels > payload.size * 5:
        # Same sanity bound as upstream: RVL never compresses better than 4x (plus slack).
        raise DecodeError(f"corrupt {what}: it claims {cols}x{rows} pixels from {payload.size} bytes")
    return decode_rvl(payload[8:], pixels).reshape(rows, cols)


def decode_compressed_depth_m(format_string: str, data: object) -> np.ndarray:
    """Decode a compressedDepth CompressedImage into an (H, W) float32 depth image in metres.

    Pixels without depth (stored as 0, or decoding to a non-positive or non-finite value) are NaN.
    `data` is the message's byte field in any form the deserialisers give. Raises `DecodeError` for an
    unknown format, a short buffer, or a payload that does not decode.
    """
    fmt = parse_format(format_string)
    raw = as_uint8(data)
    what = f"compressedDepth {fmt.encoding} {fmt.codec} payload"
    if raw.size <= CONFIG_HEADER.size:
        raise DecodeError(
            f"truncated {what}: {raw.size} bytes, expected the {CONFIG_HEADER.size}-byte config header "
            "and an image after it"
        )
    _, quant_a, quant_b = CONFIG_HEADER.unpack(raw[: CONFIG_HEADER.size].tobytes())
    stored = _decode_payload(raw[CONFIG_HEADER.size :], fmt.codec, what)
    if fmt.encoding == "32FC1":
        a, b = np.float32(quant_a), np.float32(quant_b)
        with np.errstate(divide="ignore", invalid="ignore"):
            depth = a / (stored.astype(np.float32) - b)
        depth[stored == 0] = np.nan
    else:
        depth = stored.astype(np.float32) * np.float32(0.001)
        depth[stored == 0] = np.nan
    depth[~(np.isfinite(depth) & (depth > 0))] = np.nan
    return depth


def quantization_params(depth_max_m: float, depth_quantization: float) -> tuple[float, float]:
    """Return the (a, b) inverse-depth parameters compressed_depth_image_transport derives, as float32."""
    a = np.float32(depth_quantization) * (np.float32(depth_quantization) + np.float32(1.0))
    b = np.float32(1.0) - a / np.float32(depth_max_m)
    return float(a), float(b)


def encode_compressed_depth(
    depth: np.ndarray,
    codec: str = "png",
    depth_max_m: float = 10.0,
    depth_quantization: float = 100.0,
) -> tuple[str, bytes]:
    """Encode a depth image the way compressed_depth_image_transport publishes it: (format, data).

    `depth` is either (H, W) uint16 millimetres (sent as 16UC1, values beyond `depth_max_m` zeroed) or
    (H, W) float32 metres (sent as 32FC1 quantised inverse depth; NaN, non-positive and values at or
    beyond `depth_max_m` become "no depth"). `depth_quantization` and `depth_max_m` are the publisher's
    parameters of the same names (defaults as upstream). Used to build test and simulation logs.
    """
    if codec not in CODECS:
        raise ValueError(f"codec must be one of {CODECS}, got {codec!r}")
    image = np.asarray(depth)
    if image.ndim != 2:
        raise ValueError(f"expected an (H, W) depth image, got shape {image.shape}")
    if image.dtype == np.uint16:
        encoding = "16UC1"
        stored = image.copy()
        stored[stored > np.uint16(min(int(depth_max_m * 1000.0), 0xFFFF))] = 0
        header = CONFIG_HEADER.pack(INV_DEPTH, 0.0, 0.0)
    elif image.dtype == np.float32:
        encoding = "32FC1"
        a, b = quantization_params(depth_max_m, depth_quantization)
        valid = np.isfinite(image) & (image > 0) & (image < np.float32(depth_max_m))
        with np.errstate(divide="ignore", invalid="ignore"):
            quantised = np.float32(a) / image + np.float32(b)
        quantised = np.where(valid, np.clip(quantised, 0, 0xFFFF), 0)
        stored = quantised.astype(np.uint16)  # truncation, as the C++ float -> ushort conversion
        header = CONFIG_HEADER.pack(INV_DEPTH, a, b)
    else:
        raise ValueError(f"expected uint16 millimetres or float32 metres, got {image.dtype}")
    if codec == "png":
        payload = encode_u16_png(stored)
    else:
        payload = struct.pack("<II", stored.shape[1], stored.shape[0]) + encode_rvl(stored)
    return f"{encoding}; compressedDepth {codec}", header + payload


__all__ = [
    "CONFIG_HEADER",
    "INV_DEPTH",
    "CompressedDepthFormat",
    "decode_compressed_depth_m",
    "encode_compressed_depth",
    "is_compressed_depth",
    "parse_format",
    "quantization_params",
]
