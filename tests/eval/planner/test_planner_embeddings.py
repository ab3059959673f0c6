"""The embedding pass: every frame of a dataset (travdata's video writer) through the frozen encoders, once."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from travdata.errors import FeatureSpecError
from travdata.eval.encoders import ConvEncoder, EncoderSpec, FrozenEncoder
from travdata.eval.planner import DatasetEmbeddings, FarAsMax, embed_dataset
from travdata.io import features as F
from travdata.io.dataset import LocalDataset
from travdata.io.dataset.writer import create_writer

VIDEO = (32, 32)
"""Frame height, width (LeRobot's AV1 encoder crashes below about 32 px)."""
LENGTHS = (4, 2)
"""Frames per episode (even: every episode starts on a key frame)."""
DEPTH_RANGE_M = 8.0
"""The depth video's range; the depth encoder clips at 6 m, so frames at 6-8 m all read as far."""
NO_RETURN = (0, 1)
"""(episode, frame) whose depth image has no return anywhere (0 m, the simulator's convention)."""


def _depth(ep: int, frame: int) -> np.ndarray:
    if (ep, frame) == NO_RETURN:
        return np.zeros((*VIDEO, 1), np.float32)
    ramp = np.linspace(0.5, 4.0, VIDEO[1], dtype=np.float32)[None, :, None] * np.ones((VIDEO[0], 1, 1), np.float32)
    return ramp + np.float32(0.3 * frame + 0.1 * ep)


def _colour(ep: int, frame: int) -> np.ndarray:
    return np.broadcast_to(np.array([40 * ep + 20, 30 * frame + 10, 128], np.uint8), (*VIDEO, 3)).copy()


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("embed") / "ds"
    features = {
        F.RGB: {"dtype": "video", "shape": (*VIDEO, 3), "names": ["height", "width", "channels"]},
        F.DEPTH: {"dtype": "video", "shape": (*VIDEO, 1), "names": ["height", "width", "channels"],
                  "info": {"is_depth_map": True}},
    }  # fmt: skip
    writer = create_writer(root, "local/embed", 5, features, "test", depth_max_m=DEPTH_RANGE_M)
    for ep, n in enumerate(LENGTHS):
        for frame in range(n):
            writer.add_frame({F.RGB: _colour(ep, frame), F.DEPTH: _depth(ep, frame), "task": "t"})
        writer.save_episode()
    writer.finalize()
    return root


@pytest.fixture(scope="module")
def encoders() -> tuple[FrozenEncoder, FrozenEncoder]:
    torch.manual_seed(0)
    depth = FrozenEncoder(ConvEncoder(EncoderSpec("depth", image_size=16, embed_dim=4, channels=(4, 8))))
    rgb = FrozenEncoder(ConvEncoder(EncoderSpec("rgb", image_size=16, embed_dim=3, channels=(4, 8))))
    return depth, rgb


def test_each_row_is_the_embedding_the_env_gives_that_frame(dataset: Path, encoders) -> None:
    depth_enc, rgb_enc = encoders
    emb = embed_dataset(dataset, depth_enc, rgb_enc)
    frames = LocalDataset(dataset).frames([F.DEPTH, F.RGB])
    assert len(emb) == sum(LENGTHS) and emb.depth.shape == (6, 4) and emb.rgb.shape == (6, 3)
    online_depth = FarAsMax(depth_enc)  # the PlannerEnv's depth encoder (benchmark.adapters.embed_env_encoders)
    for i in range(len(emb)):
        np.testing.assert_allclose(emb.depth[i], online_depth(frames[F.DEPTH][i : i + 1]), atol=1e-5)
        np.testing.assert_allclose(emb.rgb[i], rgb_enc(frames[F.RGB][i : i + 1]), atol=1e-5)


def test_depth_without_return_embeds_as_maximum_range(dataset: Path, encoders) -> None:
    depth_enc, rgb_enc = encoders
    emb = embed_dataset(dataset, depth_enc, rgb_enc)
    row = NO_RETURN[1]  # rows by episode then frame; the frame is in episode 0
    far = depth_enc.embed(np.full((1, *VIDEO), DEPTH_RANGE_M, np.float32))[0]
    near = depth_enc.embed(np.zeros((1, *VIDEO), np.float32))[0]
    np.testing.assert_allclose(emb.depth[row], far, atol=1e-5)
    assert not np.allclose(emb.depth[row], near, atol=1e-3)


def test_embeddings_file_round_trips(tmp_path: Path) -> None:
    emb = DatasetEmbeddings(depth=np.arange(6, dtype=np.float32).reshape(3, 2), rgb=np.ones((3, 4), np.float32))
    emb.save(tmp_path / "e.npz")
    back = DatasetEmbeddings.load(tmp_path / "e.npz")
    np.testing.assert_array_equal(back.depth, emb.depth)
    np.testing.assert_array_equal(back.rgb, emb.rgb)


def test_embeddings_file_without_colour_is_refused(tmp_path: Path) -> None:
    np.savez(tmp_path / "e.npz", depth=np.zeros((3, 2), np.float32))
    with pytest.raises(FeatureSpecError, match=r"lacks \['rgb'\]"):
        DatasetEmbeddings.load(tmp_path / "e.npz")


def test_rows_that_disagree_between_modalities_are_refused() -> None:
    with pytest.raises(FeatureSpecError, match="one row per frame"):
        DatasetEmbeddings(depth=np.zeros((3, 2), np.float32), rgb=np.zeros((4, 2), np.float32))
