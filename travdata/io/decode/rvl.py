"""RVL, the lossless run-length / variable-length depth codec of image_transport's compressedDepth.

Format (A. D. Wilson, "Fast Lossless Depth Image Compression", 2017, as used by
compressed_depth_image_transport): pixels are walked in row-major order as alternating runs: a count of
zero pixels, a count of non-zero pixels, then one value per non-zero pixel, the zigzag-coded difference
to the previous non-zero pixel. Every number is written as variable-length nibbles, 3 data bits each,
least significant group first, with bit 3 set when more nibbles follow. Nibbles fill 32-bit words from
the most significant end; words are stored little-endian, the last one zero-padded.

Both directions are vectorised with numpy except the walk over runs, which is one Python step per run.
"""

from __future__ import annotations

import numpy as np

from travdata.io.decode.errors import DecodeError

_MAX_NIBBLES = 11  # 33 bits: every count or zigzag delta of a 16-bit image fits
_SHIFTS = np.arange(28, -1, -4, dtype=np.uint32)  # nibble k of a word sits at bits 28-4k .. 31-4k


def _nibbles(payload: np.ndarray) -> np.ndarray:
    """Split the payload's little-endian 32-bit words into their nibbles, most significant first."""
    usable = payload.size - payload.size % 4
    if usable != payload.size:
        payload = np.concatenate([payload, np.zeros(4 - payload.size % 4, np.uint8)])
        usable = payload.size
    words = payload[:usable].view("<u4").astype(np.uint32)
    return ((words[:, None] >> _SHIFTS[None, :]) & 0xF).astype(np.uint8).reshape(-1)


def _values(nibbles: np.ndarray) -> np.ndarray:
    """Join variable-length nibble groups into the int64 numbers they encode (complete ones only)."""
    is_end = (nibbles & 0x8) == 0
    ends = np.flatnonzero(is_end)
    if ends.size == 0:
        return np.zeros(0, np.int64)
    count = int(ends[-1]) + 1
    index = np.arange(count, dtype=np.int64)
    is_start = np.empty(count, bool)
    is_start[0] = True
    is_start[1:] = is_end[: count - 1]
    position = index - np.maximum.accumulate(np.where(is_start, index, 0))  # nibble's place in its number
    longest = int(position.max()) + 1
    if longest > _MAX_NIBBLES:
        raise DecodeError(
            f"corrupt RVL payload: a variable-length number spans {longest} nibbles "
            f"(at most {_MAX_NIBBLES} fit a 16-bit depth image)"
        )
    weighted = (nibbles[:count] & 0x7).astype(np.int64) << (3 * position)
    totals = np.cumsum(weighted)[ends]  # < 2**63: at most 2**33 per nibble
    return np.diff(totals, prepend=0)


def decode_rvl(payload: np.ndarray, num_pixels: int) -> np.ndarray:
    """Decode an RVL payload (the bytes after its width/height) into `num_pixels` uint16 values.

    `payload` is a 1-D uint8 array. Raises `DecodeError` when the runs end before `num_pixels` pixels
    or cover more than that, which is how truncation and corruption show.
    """
    values = _values(_nibbles(payload))
    listed = values.tolist()
    heads: list[int] = []  # index in `values` of each run's zero count
    index = decoded = 0
    try:
        while decoded < num_pixels:
            heads.append(index)
            run_nonzeros = listed[index + 1]
            decoded += listed[index] + run_nonzeros
            index += 2 + run_nonzeros
    except IndexError:
        raise DecodeError(
            f"truncated RVL payload: {len(payload)} bytes end before the {num_pixels} pixels do"
        ) from None
    if decoded > num_pixels:
        raise DecodeError(f"corrupt RVL payload: runs cover {decoded} pixels, the image has {num_pixels}")
    if index > len(listed):
        raise DecodeError(
            f"truncated RVL payload: {len(payload)} bytes hold {len(listed)} numbers, the runs need {index}"
        )
    out = np.zeros(num_pixels, np.uint16)
    head = np.asarray(heads, np.int64)
    run_zeros, run_nonzeros = values[head], values[head + 1]
    total = int(run_nonzeros.sum())
    if total == 0:
        return out
    before = np.cumsum(run_nonzeros) - run_nonzeros  # non-zero pixels in earlier runs
    ramp = np.arange(total, dtype=np.int64)
    value_index = np.repeat(head + 2 - before, run_nonzeros) + ramp
    first_pixel = np.cumsum(run_zeros + run_nonzeros) - run_nonzeros  # each run's first non-zero pixel
    pixel_index = np.repeat(first_pixel - before, run_nonzeros) + ramp
    zigzag = values[value_index]
    delta = (zigzag >> 1) ^ -(zigzag & 1)
    out[pixel_index] = (np.cumsum(delta) & 0xFFFF).astype(np.uint16)
    return out


def encode_rvl(pixels: np.ndarray) -> bytes:
    """Encode uint16 pixels (any shape, row-major) as an RVL payload, without the width/height prefix.

    The inverse of `decode_rvl`, byte for byte what compressed_depth_image_transport writes; used to
    build compressedDepth messages in tests and simulation logs.
    """
    flat = np.ascontiguousarray(pixels, dtype=np.uint16).reshape(-1)
    if flat.size == 0:
        return b""
    nonzero = flat != 0
    change = np.flatnonzero(nonzero[1:] != nonzero[:-1]) + 1
    bounds = np.concatenate([[0], change, [flat.size]])
    lengths = np.diff(bounds)
    if nonzero[0]:
        lengths = np.concatenate([[0], lengths])  # streams start with a (possibly empty) zero run
    if lengths.size % 2:
        lengths = np.concatenate([lengths, [0]])  # and end with a (possibly empty) non-zero run
    run_zeros, run_nonzeros = lengths[0::2], lengths[1::2]

    current = flat[nonzero].astype(np.int64)
    previous = np.concatenate([[0], current[:-1]])
    delta = current - previous
    zigzag = (delta << 1) ^ (delta >> 63)

    runs = run_zeros.size
    header_at = 2 * np.arange(runs, dtype=np.int64) + np.cumsum(run_nonzeros) - run_nonzeros
    stream = np.empty(2 * runs + current.size, np.int64)
    is_header = np.zeros(stream.size, bool)
    is_header[header_at] = True
    is_header[header_at + 1] = True
    stream[header_at] = run_zeros
    stream[header_at + 1] = run_nonzeros
    stream[~is_header] = zigzag

    count = np.ones(stream.size, np.int64)  # nibbles per number: 3 bits each, at least one
    for group in range(1, _MAX_NIBBLES):
        count += (stream >> (3 * group)) != 0
    owner = np.repeat(np.arange(stream.size), count)
    position = np.arange(owner.size) - np.repeat(np.cumsum(count) - count, count)
    more = position < count[owner] - 1
    nibbles = ((stream[owner] >> (3 * position)) & 0x7) | (more * 0x8)
    padded = np.zeros(-(-nibbles.size // 8) * 8, np.uint32)
    padded[: nibbles.size] = nibbles
    words = (padded.reshape(-1, 8) << _SHIFTS[None, :]).sum(axis=1, dtype=np.uint64).astype("<u4")
    return words.tobytes()


__all__ = ["decode_rvl", "encode_rvl"]
