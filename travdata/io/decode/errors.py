"""The error a decoder raises when a message's content cannot become an array or record."""

from __future__ import annotations

from travdata.errors import CorruptLogError


class DecodeError(CorruptLogError):
    """A message decoded by the deserialiser, but its content is inconsistent or corrupt.

    Examples: image data whose size does not match width, height, encoding and step; an unknown
    image encoding; a compressed payload that does not decompress; NaN in odometry. The message says
    what is wrong (expected versus found); the log reader around the decoder adds file, topic and time.
    """


__all__ = ["DecodeError"]
