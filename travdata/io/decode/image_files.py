"""JPEG and PNG payloads (sensor_msgs/CompressedImage) to numpy arrays, through Pillow.

Pillow rather than OpenCV: it reports truncated and corrupt files as errors instead of returning a
partly grey image, and it is already a dependency of lerobot, matplotlib and torchvision.
"""

from __future__ import annotations

import io

import numpy as np
from PIL import Image, UnidentifiedImageError

from travdata.io.decode.errors import DecodeError

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
JPEG_SIGNATURE = b"\xff\xd8\xff"


def sniff_format(payload: bytes) -> str | None:
    """Return "png" or "jpeg" from a payload's first bytes, or None when it is neither."""
    if payload.startswith(PNG_SIGNATURE):
        return "png"
    if payload.startswith(JPEG_SIGNATURE):
        return "jpeg"
    return None


def _open(payload: bytes, what: str) -> Image.Image:
    try:
        image = Image.open(io.BytesIO(payload))
        image.load()
    except (OSError, SyntaxError, ValueError, UnidentifiedImageError, Image.DecompressionBombError) as exc:
        # Pillow raises OSError for truncation, SyntaxError for broken PNG chunks.
        raise DecodeError(f"corrupt {what} payload ({len(payload)} bytes): {exc}") from exc
    return image


def decode_rgb_file(payload: bytes, what: str = "compressed image") -> np.ndarray:
    """Decode a JPEG or PNG file into an (H, W, 3) uint8 RGB array (grey and alpha images converted)."""
    image = _open(payload, what)
    if image.mode in ("I;16", "I;16B", "I;16L", "I"):
        grey = (np.asarray(image).astype(np.uint32) >> 8).astype(np.uint8)  # 16-bit grey: keep the top byte
        return np.repeat(grey[:, :, None], 3, axis=2)
    if image.mode != "RGB":
        image = image.convert("RGB")
    return np.array(image, dtype=np.uint8)


def decode_u16_png(payload: bytes, what: str = "16-bit PNG") -> np.ndarray:
    """Decode a single-channel 16-bit PNG into an (H, W) uint16 array; raise `DecodeError` otherwise."""
    if not payload.startswith(PNG_SIGNATURE):
        raise DecodeError(f"{what} payload is not a PNG file (starts with {payload[:8]!r})")
    image = _open(payload, what)
    if image.mode not in ("I;16", "I;16B", "I;16L", "I"):
        raise DecodeError(f"{what} is a {image.mode!r} PNG, expected single-channel 16-bit greyscale")
    values = np.asarray(image)
    if values.dtype != np.uint16:
        if values.size and (values.min() < 0 or values.max() > 0xFFFF):
            raise DecodeError(f"{what} holds values outside 0..65535")
        values = values.astype(np.uint16)
    return values


def encode_u16_png(values: np.ndarray, compress_level: int = 1) -> bytes:
    """Encode an (H, W) uint16 array as a 16-bit greyscale PNG (for compressedDepth and tests)."""
    array = np.ascontiguousarray(values, dtype=np.uint16)
    if array.ndim != 2:
        raise ValueError(f"expected an (H, W) array, got shape {array.shape}")
    buffer = io.BytesIO()
    Image.fromarray(array).save(buffer, format="PNG", compress_level=compress_level)
    return buffer.getvalue()


__all__ = [
    "JPEG_SIGNATURE",
    "PNG_SIGNATURE",
    "decode_rgb_file",
    "decode_u16_png",
    "encode_u16_png",
    "sniff_format",
]
