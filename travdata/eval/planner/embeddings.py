"""The one embedding pass: every frame of a dataset through the frozen depth and colour encoders, once.

Rows come by episode then frame (the dataset facade's order, which `read_planner_columns` shares), so row i
of the embeddings belongs to row i of the planner columns. Depth goes through `FarAsMax` first, as it does
online, so a pixel without a return reads as maximum range in both.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

from travdata.errors import FeatureSpecError
from travdata.eval.planner.observation import FarAsMax
from travdata.io import features as F
from travdata.io.dataset import LocalDataset


class FrameEmbedder(Protocol):
    """An encoder that embeds N frames at once (travdata.eval.encoders.FrozenEncoder)."""

    def embed(self, frames: np.ndarray) -> np.ndarray:
        """Per-frame embeddings (N, E) of N frames."""
        ...


@dataclass(frozen=True)
class DatasetEmbeddings:
    """Per-frame embeddings of one dataset, rows by episode then frame."""

    depth: np.ndarray
    """(N, E_depth) float32: the depth encoder's embedding of each frame's depth image."""
    rgb: np.ndarray
    """(N, E_rgb) float32: the colour encoder's embedding of each frame's colour image."""

    def __post_init__(self) -> None:
        if self.depth.ndim != 2 or self.rgb.ndim != 2 or len(self.depth) != len(self.rgb):
            raise FeatureSpecError(
                f"embeddings must be (N, E) with one row per frame for both modalities, got depth "
                f"{self.depth.shape} and rgb {self.rgb.shape}"
            )

    def __len__(self) -> int:
        return len(self.depth)

    def save(self, path: Path) -> None:
        """Write both arrays to one .npz file (keys 'depth' and 'rgb')."""
        np.savez(path, depth=self.depth, rgb=self.rgb)

    @classmethod
    def load(cls, path: Path) -> DatasetEmbeddings:
        """Read a file written by `save`."""
        with np.load(path) as data:
            missing = [key for key in ("depth", "rgb") if key not in data.files]
            if missing:
                raise FeatureSpecError(f"{path}: embeddings file lacks {missing}; rebuild it with embed_dataset")
            return cls(depth=data["depth"], rgb=data["rgb"])


def embed_dataset(root: Path, depth_encoder: FrameEmbedder, rgb_encoder: FrameEmbedder) -> DatasetEmbeddings:
    """Embed every frame of the LeRobot dataset at `root`: depth (after `far_as_max`) and colour."""
    frames = LocalDataset(root).frames([F.DEPTH, F.RGB])
    depth = FarAsMax(depth_encoder).embed(frames[F.DEPTH])
    rgb = np.asarray(rgb_encoder.embed(frames[F.RGB]), np.float32)
    return DatasetEmbeddings(depth=depth, rgb=rgb)


__all__ = ["DatasetEmbeddings", "FrameEmbedder", "embed_dataset"]
