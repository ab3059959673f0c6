"""Image decoders on hand-built messages: error cases, compressedDepth format details, memory ownership."""

from __future__ import annotations

import io
import struct
from typing import Any

import numpy as np
import pytest
from PIL import Image as PILImage
from rosbags.typesys import Stores, get_typestore

from travdata.errors import CorruptLogError
from travdata.io.decode import (
    DecodeError,
    decode_color,
    decode_depth_m,
    encode_compressed_depth,
    encode_rvl,
    parse_format,
    quantization_params,
)

TS = get_typestore(Stores.ROS2_HUMBLE)
Header = TS.types["std_msgs/msg/Header"]
Time = TS.types["builtin_interfaces/msg/Time"]
Image = TS.types["sensor_msgs/msg/Image"]
CompressedImage = TS.types["sensor_msgs/msg/CompressedImage"]
HEADER = Header(stamp=Time(sec=1, nanosec=0), frame_id="camera")


def image(encoding: str, width: int, height: int, step: int, data: Any, bigendian: int = 0) -> Any:
    return Image(
        header=HEADER,
        height=height,
        width=width,
        encoding=encoding,
        is_bigendian=bigendian,
        step=step,
        data=np.asarray(data, np.uint8) if not isinstance(data, bytes | list) else data,
    )


def compressed(format_string: str, data: bytes) -> Any:
    return CompressedImage(header=HEADER, format=format_string, data=np.frombuffer(data, np.uint8))


def png(array: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    PILImage.fromarray(array).save(buffer, format="PNG")
    return buffer.getvalue()


# ---------------------------------------------------------------- raw Image


@pytest.mark.parametrize("data_kind", ["ndarray", "bytes", "list"])
def test_byte_field_may_be_array_bytes_or_list(data_kind: str) -> None:
    values = list(range(12))
    data = {"ndarray": np.array(values, np.uint8), "bytes": bytes(values), "list": values}[data_kind]
    rgb = decode_color(image("rgb8", 2, 2, 6, data))
    np.testing.assert_array_equal(rgb.reshape(-1), values)


def test_decoded_image_does_not_share_message_memory() -> None:
    data = np.arange(12, dtype=np.uint8)
    rgb = decode_color(image("rgb8", 2, 2, 6, data))
    rgb[:] = 0
    assert data[5] == 5


@pytest.mark.parametrize(
    ("encoding", "width", "height", "step", "size", "match"),
    [
        ("rgb8", 4, 3, 12, 35, r"rgb8 image 4x3, step 12: expected 36 bytes .* found 35"),
        ("rgb8", 4, 3, 12, 48, r"expected 36 bytes .* found 48"),
        ("16UC1", 4, 3, 6, 18, r"step 6 is shorter than a row \(4 px \* 2 B = 8 B\)"),
        ("32FC1", 4, 0, 16, 0, r"32FC1 image is empty: 4x0"),
    ],
    ids=["short", "long", "step-too-short", "empty"],
)
def test_raw_size_mismatch_raises(encoding: str, width: int, height: int, step: int, size: int, match: str) -> None:
    decode = decode_depth_m if encoding != "rgb8" else decode_color
    with pytest.raises(DecodeError, match=match):
        decode(image(encoding, width, height, step, np.zeros(size, np.uint8)))


def test_unknown_encoding_raises_naming_supported() -> None:
    with pytest.raises(DecodeError, match=r"unknown image encoding 'yuv422'; supported: rgb8, bgr8"):
        decode_color(image("yuv422", 2, 2, 4, np.zeros(8, np.uint8)))


@pytest.mark.parametrize(
    ("decode", "encoding", "match"),
    [(decode_color, "32FC1", "not a colour encoding"), (decode_depth_m, "rgb8", "not a depth encoding")],
    ids=["depth-as-colour", "colour-as-depth"],
)
def test_wrong_kind_of_encoding_raises(decode: Any, encoding: str, match: str) -> None:
    with pytest.raises(DecodeError, match=match):
        decode(image(encoding, 1, 1, 4 if encoding == "32FC1" else 3, np.zeros(4 if encoding == "32FC1" else 3)))


def test_decode_error_is_a_corrupt_log_error() -> None:
    assert issubclass(DecodeError, CorruptLogError)


# ---------------------------------------------------------------- CompressedImage (colour, plain PNG depth)

NOISE_PNG = png(np.random.default_rng(0).integers(0, 256, (64, 64, 3), dtype=np.uint8))


@pytest.mark.parametrize(
    ("payload", "match"),
    [
        (b"not an image at all", "neither JPEG nor PNG"),
        (b"\xff\xd8\xff\xe0" + b"\x00" * 40, "corrupt jpeg"),
        (NOISE_PNG[: len(NOISE_PNG) // 2], "corrupt png"),
        (NOISE_PNG[:200] + bytes([NOISE_PNG[200] ^ 0xFF]) + NOISE_PNG[201:], "corrupt png"),
    ],
    ids=["garbage", "broken-jpeg", "truncated-png", "flipped-byte-png"],
)
def test_corrupt_compressed_colour_raises(payload: bytes, match: str) -> None:
    with pytest.raises(DecodeError, match=match):
        decode_color(compressed("jpeg", payload))


def test_truncated_jpeg_raises() -> None:
    buffer = io.BytesIO()
    PILImage.fromarray(np.full((64, 64, 3), 100, np.uint8)).save(buffer, format="JPEG")
    with pytest.raises(DecodeError, match="corrupt jpeg"):
        decode_color(compressed("jpeg", buffer.getvalue()[:-200]))


def test_compressed_depth_is_not_colour() -> None:
    format_string, data = encode_compressed_depth(np.ones((2, 2), np.uint16))
    with pytest.raises(DecodeError, match="is depth, not a colour image"):
        decode_color(compressed(format_string, data))


def test_jpeg_cannot_be_depth() -> None:
    buffer = io.BytesIO()
    PILImage.fromarray(np.zeros((4, 4), np.uint8)).save(buffer, format="JPEG")
    with pytest.raises(DecodeError, match="lossy JPEG cannot carry depth"):
        decode_depth_m(compressed("jpeg", buffer.getvalue()))


def test_8bit_png_cannot_be_depth() -> None:
    with pytest.raises(DecodeError, match="expected single-channel 16-bit greyscale"):
        decode_depth_m(compressed("png", png(np.zeros((4, 4), np.uint8))))


def test_16bit_png_colour_keeps_top_byte() -> None:
    grey = np.array([[0, 255, 256, 65535]], np.uint16)
    rgb = decode_color(compressed("png", png(grey)))
    np.testing.assert_array_equal(rgb[0, :, 0], [0, 0, 1, 255])


# ---------------------------------------------------------------- compressedDepth


@pytest.mark.parametrize(
    ("format_string", "encoding", "codec"),
    [
        ("16UC1; compressedDepth png", "16UC1", "png"),
        ("32FC1; compressedDepth rvl", "32FC1", "rvl"),
        ("16UC1; compressedDepth", "16UC1", "png"),  # older publishers: png implied
        ("32FC1", "32FC1", "png"),  # oldest: no codec at all
    ],
)
def test_parse_format(format_string: str, encoding: str, codec: str) -> None:
    fmt = parse_format(format_string)
    assert (fmt.encoding, fmt.codec) == (encoding, codec)


@pytest.mark.parametrize(
    ("format_string", "match"),
    [
        ("16UC1; compressedDepth zstd", "unsupported compressedDepth format"),
        ("rgb8; compressedDepth png", "'rgb8'"),
    ],
)
def test_parse_bad_format_raises(format_string: str, match: str) -> None:
    with pytest.raises(DecodeError, match=match):
        parse_format(format_string)


def test_quantization_params_match_upstream_defaults() -> None:
    a, b = quantization_params(depth_max_m=10.0, depth_quantization=100.0)
    assert (a, b) == (10100.0, 1.0 - 1010.0)


def test_32fc1_inverse_depth_formula_on_known_codes() -> None:
    a, b = 10100.0, -1009.0
    codes = np.array([[0, 1, 1010, 10100]], np.uint16)
    data = struct.pack("<iff", 0, a, b) + png(codes)
    depth = decode_depth_m(compressed("32FC1; compressedDepth png", data))
    expected = [np.nan, a / (1 - b), a / (1010 - b), a / (10100 - b)]
    np.testing.assert_allclose(depth[0], np.asarray(expected, np.float32), rtol=1e-6)


def test_32fc1_beyond_depth_max_is_nan() -> None:
    depth = np.array([[0.5, 9.99, 10.0, 25.0]], np.float32)
    format_string, data = encode_compressed_depth(depth, codec="rvl", depth_max_m=10.0)
    decoded = decode_depth_m(compressed(format_string, data))
    assert np.isfinite(decoded[0, :2]).all() and np.isnan(decoded[0, 2:]).all()


def test_compressed_depth_header_without_marker_in_format_decodes() -> None:
    mm = np.array([[0, 1500, 2500]], np.uint16)
    _, data = encode_compressed_depth(mm, codec="png")
    np.testing.assert_allclose(decode_depth_m(compressed("16UC1", data)), [[np.nan, 1.5, 2.5]], rtol=1e-6)


def _rvl_payload(width: int, height: int, pixels: np.ndarray) -> bytes:
    return struct.pack("<iff", 0, 0.0, 0.0) + struct.pack("<II", width, height) + encode_rvl(pixels)


@pytest.mark.parametrize(
    ("data", "match"),
    [
        (struct.pack("<iff", 0, 0.0, 0.0), "truncated compressedDepth 16UC1 rvl payload: 12 bytes"),
        (struct.pack("<iff", 0, 0.0, 0.0) + b"\x01\x00", "RVL size prefix alone takes 8"),
        (_rvl_payload(0, 5, np.ones(5, np.uint16)), "claims 0x5 pixels"),
        (_rvl_payload(4000, 3000, np.ones(5, np.uint16)), "claims 4000x3000 pixels"),
        (_rvl_payload(4, 4, np.ones(8, np.uint16)), "truncated RVL payload"),
    ],
    ids=["header-only", "short-prefix", "zero-size", "implausible-size", "too-few-pixels"],
)
def test_corrupt_compressed_depth_rvl_raises(data: bytes, match: str) -> None:
    with pytest.raises(DecodeError, match=match):
        decode_depth_m(compressed("16UC1; compressedDepth rvl", data))


def test_corrupt_compressed_depth_png_raises() -> None:
    _, data = encode_compressed_depth(np.full((32, 32), 1234, np.uint16), codec="png")
    with pytest.raises(DecodeError, match="corrupt compressedDepth 16UC1 png payload"):
        decode_depth_m(compressed("16UC1; compressedDepth png", data[: len(data) - 30]))


@pytest.mark.parametrize("codec", ["png", "rvl"])
def test_16uc1_beyond_depth_max_is_nan(codec: str) -> None:
    mm = np.array([[500, 9999, 10000, 10001, 30000]], np.uint16)
    format_string, data = encode_compressed_depth(mm, codec=codec, depth_max_m=10.0)
    decoded = decode_depth_m(compressed(format_string, data))
    np.testing.assert_allclose(decoded, [[0.5, 9.999, 10.0, np.nan, np.nan]], rtol=1e-6)
