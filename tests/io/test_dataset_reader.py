"""The dataset facade: rows by episode then frame, columns as LeRobot's loader reads them, depth frames in metres.

Datasets are written here with LeRobot's own writer (and travdata's `create_writer` for the depth video) and
read back both through `LocalDataset` and through LeRobot's `LeRobotDataset`.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from travdata.errors import FeatureSpecError
from travdata.io import features as F
from travdata.io.dataset import TRAVDATA_META_FILE, DatasetFileError, LocalDataset
from travdata.io.dataset.writer import create_writer

FPS = 10
LENGTHS = (3, 5, 4)
"""Frames of each episode: unequal, so an order mix-up shifts rows across episodes."""
SHAPE = (8, 12)
"""Depth image height, width (image features have no codec size limit)."""
VIDEO = (32, 32)
"""Colour video height, width (LeRobot's AV1 encoder crashes below about 32 px)."""


def _numeric(ep: int, frame: int) -> dict[str, np.ndarray]:
    return {
        F.VELOCITY: np.array([ep, frame, ep * 100 + frame], np.float32),
        F.GT_ON_POOL: np.array([frame % 2], np.float32),
    }


def _depth_m(ep: int, frame: int) -> np.ndarray:
    """A depth image (H, W) float32 metres, different in every frame."""
    rng = np.random.default_rng(ep * 100 + frame)
    return rng.uniform(0.3, 6.0, SHAPE).astype(np.float32)


def _colour(ep: int, frame: int) -> np.ndarray:
    """A flat colour frame (H, W, 3) uint8 that names its episode and frame (flat: the codec keeps it)."""
    return np.broadcast_to(np.array([40 * ep + 20, 20 * frame + 10, 128], np.uint8), (*VIDEO, 3)).copy()


def _write(root: Path, depth_unit: str = "m", video: bool = False) -> Path:
    """Episodes of LENGTHS frames with numeric columns and a float32 depth image stored in `depth_unit`."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    features = {
        F.VELOCITY: {"dtype": "float32", "shape": (3,), "names": None},
        F.GT_ON_POOL: {"dtype": "float32", "shape": (1,), "names": None},
        F.DEPTH: {"dtype": "image", "shape": (*SHAPE, 1), "names": ["height", "width", "channels"],
                  "info": {"is_depth_map": True, "depth_unit": depth_unit}},
    }
    if video:
        features[F.RGB] = {"dtype": "video", "shape": (*VIDEO, 3), "names": ["height", "width", "channels"]}
    scale = 1000.0 if depth_unit == "mm" else 1.0
    ds = LeRobotDataset.create("local/facade", fps=FPS, features=features, root=root, use_videos=video)
    for ep, n in enumerate(LENGTHS):
        for frame in range(n):
            row = {**_numeric(ep, frame), F.DEPTH: (_depth_m(ep, frame) * np.float32(scale))[..., None], "task": "t"}
            if video:
                row[F.RGB] = _colour(ep, frame)
            ds.add_frame(row)
        ds.save_episode()
    ds.finalize()
    return root


@pytest.fixture(scope="module")
def written(tmp_path_factory) -> Path:
    """Three episodes, depth stored in metres; tests must not modify it."""
    return _write(tmp_path_factory.mktemp("facade") / "ds")


@pytest.fixture(scope="module")
def shuffled(written, tmp_path_factory) -> Path:
    """`written` with the data file's rows stored in a shuffled order (same rows, same index values)."""
    root = tmp_path_factory.mktemp("shuffled") / "ds"
    shutil.copytree(written, root)
    path = next((root / "data").rglob("*.parquet"))
    table = pq.read_table(path)
    pq.write_table(table.take(np.random.default_rng(0).permutation(table.num_rows)), path)
    return root


def _expected_keys() -> tuple[np.ndarray, np.ndarray]:
    episode = np.concatenate([np.full(n, ep) for ep, n in enumerate(LENGTHS)])
    frame = np.concatenate([np.arange(n) for n in LENGTHS])
    return episode, frame


def test_episodes_fps_and_row_keys(written) -> None:
    ds = LocalDataset(written)
    episode, frame = _expected_keys()
    assert ds.fps == FPS and len(ds) == sum(LENGTHS)
    np.testing.assert_array_equal(ds.episode_index, episode)
    np.testing.assert_array_equal(ds.frame_index, frame)
    assert [(e.index, e.length, e.start, e.stop) for e in ds.episodes] == [(0, 3, 0, 3), (1, 5, 3, 8), (2, 4, 8, 12)]
    velocity = ds.columns([F.VELOCITY])[F.VELOCITY]
    for e in ds.episodes:
        np.testing.assert_array_equal(velocity[e.rows, 0], e.index)


def test_columns_are_the_written_values_and_lerobots_items_in_episode_frame_order(written) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    cols = LocalDataset(written).columns([F.VELOCITY, F.GT_ON_POOL])
    episode, frame = _expected_keys()
    written_rows = [_numeric(int(e), int(f)) for e, f in zip(episode, frame, strict=True)]
    for name in (F.VELOCITY, F.GT_ON_POOL):
        np.testing.assert_array_equal(cols[name].reshape(len(episode), -1), np.stack([r[name] for r in written_rows]))
    lerobot = LeRobotDataset("local/facade", root=written)
    items = [lerobot[i] for i in range(len(lerobot))]
    items.sort(key=lambda item: (int(item[F.EPISODE_INDEX]), int(item[F.FRAME_INDEX])))
    for name in (F.VELOCITY, F.GT_ON_POOL):
        theirs = np.stack([item[name].numpy() for item in items])
        assert cols[name].dtype == theirs.dtype and cols[name].shape == theirs.shape
        np.testing.assert_array_equal(cols[name], theirs)


def test_rows_stored_out_of_order_come_by_episode_then_frame(written, shuffled) -> None:
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    ours, theirs = LocalDataset(shuffled), LeRobotDataset("local/facade", root=shuffled)
    stored_episode = np.asarray(theirs.hf_dataset.with_format("numpy")[F.EPISODE_INDEX])
    assert np.any(np.diff(stored_episode) < 0)  # LeRobot's own order is the shuffled file's
    cols = ours.columns([F.VELOCITY])
    np.testing.assert_array_equal(cols[F.VELOCITY], LocalDataset(written).columns([F.VELOCITY])[F.VELOCITY])
    np.testing.assert_array_equal(ours.to_stored_order(cols[F.VELOCITY]),
                                  theirs.hf_dataset.with_format("numpy")[F.VELOCITY])


@pytest.mark.parametrize("unit", ["m", "mm"])
def test_depth_frames_are_metres_equal_to_the_stored_values(tmp_path, unit) -> None:
    root = _write(tmp_path / "ds", depth_unit=unit)
    frames = LocalDataset(root).frames([F.DEPTH])[F.DEPTH]
    episode, frame = _expected_keys()
    stored = np.stack([_depth_m(int(e), int(f)) for e, f in zip(episode, frame, strict=True)])
    if unit == "mm":
        stored = (stored * np.float32(1000.0)) / np.float32(1000.0)  # what was stored, read back in metres
    assert frames.dtype == np.float32 and frames.shape == (len(episode), *SHAPE)
    np.testing.assert_array_equal(frames, stored)


def test_lerobot_alone_returns_millimetres(written) -> None:
    """Why the facade asks for metres: LeRobot 0.6 returns depth in millimetres by default."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    first = LeRobotDataset("local/facade", root=written)[0][F.DEPTH].numpy()[0]
    np.testing.assert_allclose(first, _depth_m(0, 0) * 1000.0, rtol=1e-6)


def _write_videos(root: Path, lengths: tuple[int, ...]) -> Path:
    """Colour and depth videos (travdata's writer, depth over [0, 8.19] m), frames naming episode and frame."""
    features = {
        F.RGB: {"dtype": "video", "shape": (*VIDEO, 3), "names": ["height", "width", "channels"]},
        F.DEPTH: {"dtype": "video", "shape": (*VIDEO, 1), "names": ["height", "width", "channels"],
                  "info": {"is_depth_map": True}},
    }
    writer = create_writer(root, "local/video", FPS, features, "test", depth_max_m=8.19)
    for ep, n in enumerate(lengths):
        for frame in range(n):
            depth = np.full((*VIDEO, 1), 1.0 + 0.5 * frame + 0.1 * ep, np.float32)
            writer.add_frame({F.RGB: _colour(ep, frame), F.DEPTH: depth, "task": "t"})
        writer.save_episode()
    writer.finalize()
    return root


VIDEO_LENGTHS = (4, 6, 2)
"""Even lengths: every episode starts on a key frame of the videos (LeRobot's GOP is 2); odd ones are below."""


def test_colour_video_and_depth_video_frames_by_episode_then_frame(tmp_path) -> None:
    frames = LocalDataset(_write_videos(tmp_path / "ds", VIDEO_LENGTHS)).frames([F.RGB, F.DEPTH])
    episode = np.concatenate([np.full(n, ep) for ep, n in enumerate(VIDEO_LENGTHS)])
    frame = np.concatenate([np.arange(n) for n in VIDEO_LENGTHS])
    colour = np.stack([_colour(int(e), int(f)) for e, f in zip(episode, frame, strict=True)])
    assert frames[F.RGB].dtype == np.uint8 and frames[F.RGB].shape == colour.shape
    assert np.abs(frames[F.RGB].astype(int) - colour.astype(int)).max() <= 6  # lossy AV1 on flat frames
    depth = (1.0 + 0.5 * frame + 0.1 * episode)[:, None, None] * np.ones(VIDEO)
    assert frames[F.DEPTH].dtype == np.float32 and frames[F.DEPTH].shape == depth.shape
    np.testing.assert_allclose(frames[F.DEPTH], depth, atol=8.19 / 4095)  # one 12-bit step


@pytest.mark.parametrize("lengths", [(3, 4), (5, 3, 2)])
def test_episodes_starting_between_key_frames_decode_every_frame(tmp_path, lengths) -> None:
    """One writer's episodes of odd lengths start between the videos' key frames; every frame still decodes
    (depth needs closed GOPs: writer.depth_encoder_config)."""
    frames = LocalDataset(_write_videos(tmp_path / "ds", lengths)).frames([F.RGB, F.DEPTH])
    episode = np.concatenate([np.full(n, ep) for ep, n in enumerate(lengths)])
    frame = np.concatenate([np.arange(n) for n in lengths])
    depth = (1.0 + 0.5 * frame + 0.1 * episode)[:, None, None] * np.ones(VIDEO)
    np.testing.assert_allclose(frames[F.DEPTH], depth, atol=8.19 / 4095)
    assert frames[F.RGB].shape[0] == sum(lengths)


def test_columns_name_every_missing_or_image_feature(written) -> None:
    with pytest.raises(FeatureSpecError, match=r"lacks \['nope', 'also\.nope'\]; \['observation\.images\.depth'\]"):
        LocalDataset(written).columns(["nope", F.VELOCITY, "also.nope", F.DEPTH])


def test_frames_refuse_a_numeric_feature(written) -> None:
    with pytest.raises(FeatureSpecError, match=r"no image feature 'observation\.velocity'"):
        LocalDataset(written).frames([F.VELOCITY])


@pytest.mark.parametrize("content", [None, '{"fps": 10}', "{", "[1]"])
def test_travdata_meta_when_present(written, tmp_path, content) -> None:
    root = tmp_path / "ds"
    shutil.copytree(written, root)
    if content is not None:
        (root / TRAVDATA_META_FILE).write_text(content)
    ds = LocalDataset(root, check_videos=False)
    if content is None or content.startswith("{\""):
        assert ds.travdata_meta() == (None if content is None else json.loads(content))
    else:
        with pytest.raises(DatasetFileError, match=r"meta/travdata\.json"):
            ds.travdata_meta()
