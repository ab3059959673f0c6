"""Turning a ROS byte field (numpy array, bytes or list, depending on the deserialiser) into a uint8 array."""

from __future__ import annotations

from typing import Any

import numpy as np

from travdata.io.decode.errors import DecodeError


def as_uint8(data: Any, field: str = "data") -> np.ndarray:
    """Return a ROS `uint8[]` field as a 1-D uint8 numpy array, without copying where possible.

    rosbags yields numpy uint8 arrays, the mcap ROS1/ROS2 decoders yield `bytes`, and messages built by
    hand may carry lists of ints; all are accepted. The result may share memory with `data` and may be
    read-only: callers copy before writing. `field` names the field in the error raised for values
    that are not bytes.
    """
    if isinstance(data, np.ndarray):
        if data.dtype == np.uint8:
            return data.reshape(-1)
        if data.dtype.kind in "iu" and (data.size == 0 or (data.min() >= 0 and data.max() <= 255)):
            return data.astype(np.uint8).reshape(-1)
        raise DecodeError(f"field {field!r} holds {data.dtype} values, expected bytes (uint8)")
    if isinstance(data, bytes | bytearray | memoryview):
        return np.frombuffer(data, dtype=np.uint8)
    try:
        return np.asarray(data, dtype=np.uint8).reshape(-1)
    except (OverflowError, ValueError, TypeError) as exc:
        raise DecodeError(
            f"field {field!r} is a {type(data).__name__} that is not a sequence of bytes (0..255)"
        ) from exc


def as_bytes(data: Any, field: str = "data") -> bytes:
    """Return a ROS `uint8[]` field as `bytes` (for codecs that need a bytes-like object)."""
    if isinstance(data, bytes):
        return data
    return as_uint8(data, field).tobytes()


__all__ = ["as_bytes", "as_uint8"]
