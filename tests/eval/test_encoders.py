"""Frozen encoders: self-supervised colour training, depth input, artifacts, per-frame cache.

Reading a dataset's frames (colour, depth in metres) is the dataset facade's: tests/io/test_dataset_reader.py."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from travdata.errors import CheckpointError
from travdata.eval.encoders import (
    AutoencoderConfig,
    ConvEncoder,
    EncoderSpec,
    FrozenEncoder,
    load_encoder,
    save_encoder,
    to_input,
    train_colour_encoder,
)

RGB_SPEC = EncoderSpec("rgb", image_size=32, embed_dim=16, channels=(8, 16, 16))
DEPTH_SPEC = EncoderSpec("depth", image_size=32, embed_dim=8, channels=(8, 16, 16), max_depth_m=4.0)


@pytest.fixture(autouse=True)
def _one_thread() -> None:
    torch.set_num_threads(1)


def squares(n: int, size: int = 32, seed: int = 0) -> np.ndarray:
    """Colour frames: a grey floor with one coloured square at a random place (structure to learn)."""
    rng = np.random.default_rng(seed)
    frames = np.full((n, size, size, 3), 90, np.uint8)
    for f in frames:
        x, y = rng.integers(0, size - 10, 2)
        f[y : y + 10, x : x + 10] = rng.choice([[220, 40, 40], [40, 200, 60], [50, 60, 230]])
    return frames


def test_colour_autoencoder_beats_the_mean_image() -> None:
    frames = squares(256)
    encoder, losses = train_colour_encoder(frames, RGB_SPEC, AutoencoderConfig(steps=400, batch_size=32, lr=3e-3))
    x = to_input(frames, RGB_SPEC)
    mean_image_mse = float(((x - x.mean(0, keepdim=True)) ** 2).mean())
    assert np.mean(losses[-20:]) < 0.5 * mean_image_mse, (np.mean(losses[-20:]), mean_image_mse)
    emb = FrozenEncoder(encoder).embed(frames[:8])
    assert emb.shape == (8, 16) and np.abs(emb).max() < 1.0


def test_depth_input_clips_range_and_treats_invalid_as_far() -> None:
    depth = np.array([[[0.5, 8.0], [np.nan, np.inf]]], np.float32)
    x = to_input(depth, EncoderSpec("depth", image_size=8, channels=(4,), max_depth_m=4.0))
    assert x.shape == (1, 1, 8, 8)
    assert x.min() >= 0.0 and x.max() <= 1.0
    # area-resizing 2x2 -> 8x8 repeats pixels: 0.5 m -> 0.125, the rest -> 1.0
    np.testing.assert_allclose(x[0, 0, :4, :4].numpy(), 0.125)
    np.testing.assert_allclose(x[0, 0, 4:, :].numpy(), 1.0)


def test_artifact_round_trip_gives_the_same_embeddings(tmp_path: Path) -> None:
    torch.manual_seed(0)
    module = ConvEncoder(DEPTH_SPEC)
    digest = save_encoder(tmp_path / "depth.safetensors", module)
    loaded = load_encoder(tmp_path / "depth.safetensors")
    depth = np.random.default_rng(0).uniform(0, 5, (4, 40, 40)).astype(np.float32)
    np.testing.assert_array_equal(loaded.embed(depth), FrozenEncoder(module).embed(depth))
    assert loaded.digest == digest and loaded.spec == DEPTH_SPEC


def test_corrupt_artifact_is_a_checkpoint_error(tmp_path: Path) -> None:
    (tmp_path / "bad.safetensors").write_bytes(b"\x00" * 16)
    with pytest.raises(CheckpointError, match="cannot read"):
        load_encoder(tmp_path / "bad.safetensors")


def test_history_stack_is_the_concatenation_of_frame_embeddings() -> None:
    torch.manual_seed(0)
    enc = FrozenEncoder(ConvEncoder(RGB_SPEC))
    stack = squares(3, seed=4)
    out = enc(stack)
    assert out.shape == enc.output_shape(stack.shape) == (48,)
    np.testing.assert_allclose(out, enc.embed(stack).reshape(-1), atol=1e-6)
    # sliding the history by one frame reuses two remembered embeddings
    calls = []
    enc.module.register_forward_hook(lambda m, i, o: calls.append(i[0].shape[0]))
    enc(np.concatenate([stack[1:], squares(1, seed=9)]))
    assert calls == [1]


def test_frozen_encoder_plugs_into_the_planner_environment() -> None:
    from travdata.sim.planner_env import FrameEncoder

    torch.manual_seed(0)
    enc = FrozenEncoder(ConvEncoder(DEPTH_SPEC))
    assert isinstance(enc, FrameEncoder)
    stack = np.random.default_rng(0).uniform(0.2, 5.0, (3, 24, 24)).astype(np.float32)
    out = enc(stack)
    assert out.dtype == np.float32 and out.shape == enc.output_shape(stack.shape) == (24,)
