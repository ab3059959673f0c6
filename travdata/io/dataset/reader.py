"""The dataset facade: one checked, offline, local LeRobot v3 dataset with its rows in one order.

Every reader of a dataset in travdata (relabelling, the offline buffers, the encoders, the benchmark) goes
through `LocalDataset`, so they all see the same rows in the same order:

    ROW ORDER: by episode_index, then frame_index (ascending).

LeRobot's own order (`hf_dataset`, and `dataset[i]`) is the order the data parquet files are stored in;
for datasets LeRobot's writer and its dataset tools write the two agree, but travdata never relies on it:
`stored_rows` maps the facade's rows to the stored ones, and `to_stored_order` turns per-row values back
into the stored order (what LeRobot's `modify_features` expects for added columns).

Opening checks the folder first and keeps the Hugging Face Hub off (`travdata.io.dataset.check`). Depth
frames come in metres (LeRobot 0.6 returns millimetres unless asked for metres); the LeRobotDataset behind
`lerobot()` is opened in the unit the dataset stores depth in, so its in-memory statistics equal
meta/stats.json (LeRobot rescales depth statistics to the unit it returns frames in, and a writer that copies
those statistics would store them scaled).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from travdata.errors import FeatureSpecError
from travdata.io.dataset.check import (
    DEPTH_UNITS,
    REPO_ID,
    check_local_dataset,
    depth_keys,
    hub_offline,
    stored_depth_unit,
)
from travdata.io.dataset.errors import DatasetFileError
from travdata.io.features import EPISODE_INDEX, FRAME_INDEX

TRAVDATA_META_FILE = "meta/travdata.json"
"""travdata's conversion record inside a dataset (source logs, mapping, provenance); LeRobot's tools drop it."""
IMAGE_DTYPES = ("image", "video")
"""Feature dtypes `frames` decodes; every other feature is a column."""


@dataclass(frozen=True)
class Episode:
    """One episode: its index and where its rows lie in the facade's row order."""

    index: int
    """episode_index."""
    start: int
    """First row (facade order)."""
    stop: int
    """One past the last row (facade order)."""

    def __post_init__(self) -> None:
        if not 0 <= self.start < self.stop:
            raise ValueError(f"episode {self.index}: rows [{self.start}, {self.stop}) are not a non-empty range")

    @property
    def length(self) -> int:
        """Frames in the episode."""
        return self.stop - self.start

    @property
    def rows(self) -> slice:
        """The episode's rows in arrays the facade returns."""
        return slice(self.start, self.stop)


def open_local_dataset(root: str | Path, depth_unit: str | None = None, check_videos: bool = True):
    """The LeRobotDataset at the local folder `root`, checked first and opened without any network access.

    Args:
        root: the dataset's root folder (holding meta/info.json).
        depth_unit: unit depth frames are returned in ('m' or 'mm'); None, the unit the dataset stores, keeps
            `dataset.meta.stats` equal to meta/stats.json (use None when writing a dataset from this one).
        check_videos: also read every video file to its last packet (False for readers of numeric columns
            only, which never decode a frame; the files must exist and be non-empty either way).

    Raises DatasetFileError naming the dataset and what is wrong; never downloads or writes into `root`.
    Prefer `LocalDataset`, which also fixes the row order; this is its way into LeRobot.
    """
    root = Path(root)
    info = check_local_dataset(root, check_videos)
    return _open_checked(root, stored_depth_unit(info, root) if depth_unit is None else depth_unit)


def _open_checked(root: Path, unit: str):
    """LeRobotDataset(root) with depth in `unit`, the Hub off; the folder has passed check_local_dataset."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset  # heavy (torch): only when a dataset is opened

    if unit not in DEPTH_UNITS:
        raise ValueError(f"depth_unit must be one of {DEPTH_UNITS}, got {unit!r}")
    with hub_offline():
        try:
            return LeRobotDataset(REPO_ID, root=root, download_videos=False, depth_output_unit=unit)
        except (OSError, ValueError, KeyError, TypeError, RuntimeError) as exc:
            # What the checks cannot see (a corrupt page inside a parquet file, a schema that does not match
            # info.json) surfaces here, from pyarrow / datasets / LeRobot; offline, never from the Hub.
            raise DatasetFileError(f"dataset {root} cannot be opened: {type(exc).__name__}: {exc}") from exc


class LocalDataset:
    """A local LeRobot v3 dataset, checked and opened offline; rows by episode_index, then frame_index.

    Args:
        root: the dataset's root folder (holding meta/info.json).
        check_videos: read every video to its last packet when opening (the default; needed before `frames`
            or a copy of the videos). False for readers of numeric columns: the videos must still exist.

    Raises DatasetFileError (one line naming the dataset and the file) for a damaged folder.
    """

    def __init__(self, root: str | Path, check_videos: bool = True) -> None:
        self.root = Path(root)
        self._videos_checked = check_videos
        self.info: dict[str, Any] = check_local_dataset(self.root, check_videos)
        """meta/info.json, checked."""
        self._unit = stored_depth_unit(self.info, self.root)
        dataset = _open_checked(self.root, self._unit)
        self._opened: dict[str, Any] = {self._unit: dataset}
        """Depth unit -> the LeRobotDataset opened with it."""
        keys = dataset.hf_dataset.select_columns([EPISODE_INDEX, FRAME_INDEX]).with_format("numpy")[:]
        episode, frame = np.asarray(keys[EPISODE_INDEX]).reshape(-1), np.asarray(keys[FRAME_INDEX]).reshape(-1)
        self.stored_rows: np.ndarray = np.lexsort((frame, episode))
        """(N,) int: row i of the facade is row stored_rows[i] of LeRobot's own order (`hf_dataset`)."""
        self.episode_index: np.ndarray = episode[self.stored_rows]
        """(N,) episode of each row, ascending."""
        self.frame_index: np.ndarray = frame[self.stored_rows]
        """(N,) position of each row within its episode, ascending within an episode."""
        starts = np.flatnonzero(np.diff(self.episode_index, prepend=self.episode_index[:1] - 1))
        stops = [*starts[1:], len(self.episode_index)]
        self.episodes: tuple[Episode, ...] = tuple(
            Episode(int(self.episode_index[a]), int(a), int(b)) for a, b in zip(starts, stops, strict=True)
        )
        """Every episode, by episode_index."""

    @property
    def fps(self) -> float:
        """Frames per second (LeRobot stores a whole number)."""
        return float(self.info["fps"])

    @property
    def features(self) -> dict[str, dict]:
        """LeRobot's feature table (name -> dtype, shape, names, info) as LeRobot loads it (shapes as tuples)."""
        return self.lerobot().meta.features

    @property
    def column_names(self) -> list[str]:
        """Every column `columns` can read (numeric features and LeRobot's index columns), in stored order."""
        return list(self.lerobot().hf_dataset.column_names)

    @property
    def depth_keys(self) -> list[str]:
        """Image and video features LeRobot treats as depth maps."""
        return depth_keys(self.info)

    @property
    def image_keys(self) -> list[str]:
        """Features `frames` decodes (image and video features)."""
        return [k for k, f in self.features.items() if f.get("dtype") in IMAGE_DTYPES]

    def __len__(self) -> int:
        return len(self.stored_rows)

    def lerobot(self, depth_unit: str | None = None):
        """The LeRobotDataset behind the facade (LeRobot's own row order), depth in `depth_unit` (None: stored).

        For LeRobot's own tools (e.g. `modify_features`); keep None when writing a dataset from this one.
        """
        unit = self._unit if depth_unit is None else depth_unit
        if unit not in self._opened:
            self._opened[unit] = _open_checked(self.root, unit)
        return self._opened[unit]

    def columns(self, names: Sequence[str]) -> dict[str, np.ndarray]:
        """Numeric columns `names` -> arrays (N, *shape) in the facade's row order, dtypes as stored.

        Shapes as LeRobot's loader gives them: a feature of shape (1,) comes as (N,). Raises FeatureSpecError
        naming every name the dataset lacks or that is an image (use `frames`).
        """
        names = list(dict.fromkeys(names))
        hf = self.lerobot().hf_dataset
        available, image_keys = set(hf.column_names), set(self.image_keys)
        missing = [n for n in names if n not in available and n not in image_keys]
        images = [n for n in names if n in image_keys]
        if missing or images:
            problems = [f"lacks {missing}"] if missing else []
            problems += [f"{images} are images: read them with frames()"] if images else []
            raise FeatureSpecError(f"dataset {self.root}: {'; '.join(problems)}")
        if not names:
            return {}
        table = hf.select_columns(names).with_format("numpy")[:]
        return {n: np.asarray(table[n])[self.stored_rows] for n in names}

    def frames(self, keys: Sequence[str]) -> dict[str, np.ndarray]:
        """Decoded frames of image / video features `keys`, in the facade's row order, in one pass.

        Colour: (N, H, W, 3) uint8. Depth: (N, H, W) float32 metres (LeRobot's dequantised depth video, or the
        stored depth image converted from its unit). Decoding is slow (every video of the dataset is decoded
        for each frame, by LeRobot); embed once and cache. Raises FeatureSpecError for a key that is no image.
        """
        import torch  # heavy: only when frames are decoded

        keys = list(dict.fromkeys(keys))
        if not keys:
            return {}
        bad = [k for k in keys if k not in self.image_keys]
        if bad:
            raise FeatureSpecError(
                f"{self.root}: dataset has no image feature {', '.join(map(repr, bad))}; it has "
                f"{sorted(self.features)}"
            )
        if not self._videos_checked:
            check_local_dataset(self.root, check_videos=True)
            self._videos_checked = True
        dataset = self.lerobot(depth_unit="m")
        out: dict[str, list[np.ndarray]] = {k: [] for k in keys}
        for row in self.stored_rows.tolist():
            item = dataset[row]
            for key in keys:
                value = item[key]
                arr = value.numpy() if isinstance(value, torch.Tensor) else np.asarray(value)
                out[key].append(_frame_array(arr))
        return {k: np.stack(v) for k, v in out.items()}

    def to_stored_order(self, values: np.ndarray) -> np.ndarray:
        """Per-row values (N, ...) in the facade's order -> the same values in LeRobot's stored row order."""
        values = np.asarray(values)
        if len(values) != len(self):
            raise FeatureSpecError(f"dataset {self.root}: {len(values)} values for {len(self)} rows")
        out = np.empty_like(values)
        out[self.stored_rows] = values
        return out

    def travdata_meta(self) -> dict[str, Any] | None:
        """travdata's conversion record (meta/travdata.json), or None when the dataset has none.

        LeRobot's dataset tools (delete / split / merge episodes) do not copy it, so an edited dataset has none.
        Raises DatasetFileError when the file exists but is not a JSON object.
        """
        path = self.root / TRAVDATA_META_FILE
        if not path.is_file():
            return None
        try:
            record = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise DatasetFileError(f"dataset {self.root}: {TRAVDATA_META_FILE} cannot be read as JSON ({exc})") from exc
        if not isinstance(record, dict):
            raise DatasetFileError(f"dataset {self.root}: {TRAVDATA_META_FILE} holds {type(record).__name__}, "
                                   "not a JSON object")
        return record


def _frame_array(arr: np.ndarray) -> np.ndarray:
    """One frame as LeRobot returns it (channel-first) -> (H, W, 3) uint8 colour or (H, W) float32 depth."""
    if arr.ndim == 3 and arr.shape[0] in (1, 3):
        arr = np.moveaxis(arr, 0, -1)
    if arr.shape[-1] == 3:
        return np.clip(np.rint(arr * 255.0), 0, 255).astype(np.uint8) if arr.dtype != np.uint8 else arr
    return arr[..., 0].astype(np.float32)


__all__ = [
    "TRAVDATA_META_FILE",
    "Episode",
    "LocalDataset",
    "open_local_dataset",
]
