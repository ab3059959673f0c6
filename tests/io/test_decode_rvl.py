"""RVL codec: round trips, byte-exactness against a literal per-pixel port of the reference, corruption."""

from __future__ import annotations

import numpy as np
import pytest

from travdata.io.decode import DecodeError, decode_rvl, encode_rvl


def reference_encode(pixels: np.ndarray) -> bytes:
    """A one-pixel-at-a-time transcription of the reference CompressRVL, to pin the byte format."""
    words: list[int] = []
    state = {"word": 0, "nibbles": 0}

    def put(value: int) -> None:
        while True:
            nibble = value & 0x7
            value >>= 3
            if value:
                nibble |= 0x8
            state["word"] = ((state["word"] << 4) | nibble) & 0xFFFFFFFF
            state["nibbles"] += 1
            if state["nibbles"] == 8:
                words.append(state["word"])
                state["word"] = state["nibbles"] = 0
            if not value:
                return

    flat = [int(v) for v in pixels.reshape(-1)]
    i, previous = 0, 0
    while i < len(flat):
        zeros = 0
        while i < len(flat) and flat[i] == 0:
            i, zeros = i + 1, zeros + 1
        put(zeros)
        nonzeros = 0
        while i + nonzeros < len(flat) and flat[i + nonzeros] != 0:
            nonzeros += 1
        put(nonzeros)
        for _ in range(nonzeros):
            delta = flat[i] - previous
            put(((delta << 1) ^ (delta >> 31)) & 0xFFFFFFFF)
            previous = flat[i]
            i += 1
    if state["nibbles"]:
        words.append((state["word"] << 4 * (8 - state["nibbles"])) & 0xFFFFFFFF)
    return np.asarray(words, "<u4").tobytes()


def _pixels(kind: str) -> np.ndarray:
    rng = np.random.default_rng(3)
    if kind == "all-zero":
        return np.zeros((6, 7), np.uint16)
    if kind == "no-zero":
        return rng.integers(1, 65536, (6, 7)).astype(np.uint16)
    if kind == "single":
        return np.array([[4321]], np.uint16)
    if kind == "extremes":  # largest possible deltas both ways
        return np.array([[65535, 1, 65535, 0, 0, 1, 65535]], np.uint16)
    if kind == "zero-runs":
        pixels = rng.integers(400, 6000, (30, 40)).astype(np.uint16)
        pixels[:5] = 0  # leading zero run spanning rows
        pixels[10, 3:30] = 0
        pixels[-1, -7:] = 0  # trailing zero run
        pixels[rng.random(pixels.shape) < 0.2] = 0  # short scattered runs
        return pixels
    assert kind == "random"
    return rng.integers(0, 65536, (17, 13)).astype(np.uint16)


KINDS = ["all-zero", "no-zero", "single", "extremes", "zero-runs", "random"]


@pytest.mark.parametrize("kind", KINDS)
def test_round_trip(kind: str) -> None:
    pixels = _pixels(kind)
    payload = np.frombuffer(encode_rvl(pixels), np.uint8)
    np.testing.assert_array_equal(decode_rvl(payload, pixels.size).reshape(pixels.shape), pixels)


@pytest.mark.parametrize("kind", KINDS)
def test_encoder_matches_reference_bytes(kind: str) -> None:
    pixels = _pixels(kind)
    assert encode_rvl(pixels) == reference_encode(pixels)


def test_zero_runs_compress() -> None:
    pixels = np.zeros((480, 640), np.uint16)
    pixels[200:210] = 1000
    assert len(encode_rvl(pixels)) < 0.01 * pixels.nbytes


def test_truncated_payload_raises() -> None:
    pixels = _pixels("zero-runs")
    payload = np.frombuffer(encode_rvl(pixels), np.uint8)
    with pytest.raises(DecodeError, match="truncated RVL"):
        decode_rvl(payload[: payload.size // 2], pixels.size)


def test_runs_longer_than_image_raise() -> None:
    pixels = _pixels("zero-runs")
    payload = np.frombuffer(encode_rvl(pixels), np.uint8)
    with pytest.raises(DecodeError, match=r"runs cover \d+ pixels, the image has 100"):
        decode_rvl(payload, 100)


def test_endless_continuation_raises() -> None:
    with pytest.raises(DecodeError, match="nibbles"):
        decode_rvl(np.concatenate([np.full(60, 0xFF, np.uint8), np.zeros(4, np.uint8)]), 10)
