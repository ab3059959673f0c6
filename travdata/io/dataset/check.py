"""Check a local LeRobot dataset folder before LeRobot opens it, and keep LeRobot off the network.

LeRobot treats a local folder as a cache of a Hub repository: when a metadata file, a data file or a video is
missing it asks the Hub for the dataset's versions and downloads the missing files into the folder. For a user's
own dataset that is wrong twice (a network call, and writes into the user's folder), and what comes back is a
traceback. So every open of a local dataset in travdata goes through `travdata.io.dataset.reader`, which

* checks the folder first (`check_local_dataset`): meta/info.json readable and v3.0, the episode, task and data
  parquet files present and readable (footers read, so a truncated file is caught), the frame count in agreement,
  and every data and video file an episode names present (videos read to their last packet); each problem is
  one DatasetFileError naming the dataset and the file;
* opens it with the Hub switched off (`hub_offline`), so a check this module lacks still ends in an error and
  never in a download.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from travdata.io.dataset.errors import DatasetFileError

REPO_ID = "local/dataset"
"""The repo id LeRobot is given for a local folder (it names a Hub repository; offline it names nothing)."""
CODEBASE_MAJOR = "v3"
"""LeRobot dataset format versions travdata reads (v3.x)."""
INFO_FILE = Path("meta") / "info.json"
DEPTH_UNITS = ("m", "mm")
"""Depth units LeRobot knows (features[key]['info']['depth_unit'])."""
_OFFLINE_ENV = ("HF_HUB_OFFLINE", "HF_DATASETS_OFFLINE")
_INFO_KEYS = ("codebase_version", "features", "fps", "total_episodes", "total_frames", "data_path")


@contextmanager
def hub_offline() -> Iterator[None]:
    """Switch Hugging Face Hub and `datasets` network access off for the duration (restored afterwards).

    Sets HF_HUB_OFFLINE and HF_DATASETS_OFFLINE (for anything that reads the environment later, e.g. a worker
    process) and the flags huggingface_hub and datasets read at call time, which they fixed from the
    environment when first imported. Every Hub request then raises huggingface_hub's OfflineModeIsEnabled
    instead of opening a connection. Not thread-safe: it changes process-wide settings.
    """
    import datasets.config as datasets_config
    import huggingface_hub.constants as hub_constants

    saved_env = {name: os.environ.get(name) for name in _OFFLINE_ENV}
    saved = (hub_constants.HF_HUB_OFFLINE, datasets_config.HF_HUB_OFFLINE, datasets_config.HF_DATASETS_OFFLINE)
    os.environ.update(dict.fromkeys(_OFFLINE_ENV, "1"))
    hub_constants.HF_HUB_OFFLINE = True
    datasets_config.HF_HUB_OFFLINE = datasets_config.HF_DATASETS_OFFLINE = True
    try:
        yield
    finally:
        for name, value in saved_env.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value
        hub_constants.HF_HUB_OFFLINE, datasets_config.HF_HUB_OFFLINE, datasets_config.HF_DATASETS_OFFLINE = saved


def read_info(root: Path) -> dict[str, Any]:
    """meta/info.json of the dataset folder `root`, checked to be a LeRobot v3 dataset's."""
    root = Path(root)
    if not root.exists():
        raise DatasetFileError(f"dataset {root} does not exist")
    if not root.is_dir():
        raise DatasetFileError(f"dataset {root} is a file, not a dataset folder; pass the dataset's root folder")
    path = root / INFO_FILE
    if not path.is_file():
        raise DatasetFileError(f"{root} is not a LeRobot dataset (no meta/info.json); pass the dataset's root folder")
    try:
        info = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise DatasetFileError(f"dataset {root}: meta/info.json cannot be read as JSON ({exc})") from exc
    if not isinstance(info, dict):
        raise DatasetFileError(f"dataset {root}: meta/info.json holds {type(info).__name__}, not a JSON object")
    missing = [key for key in _INFO_KEYS if key not in info]
    if missing:
        raise DatasetFileError(f"dataset {root}: meta/info.json lacks {', '.join(missing)}")
    version = str(info["codebase_version"])
    if not version.startswith(CODEBASE_MAJOR):
        raise DatasetFileError(
            f"dataset {root} is in LeRobot format {version}; travdata reads {CODEBASE_MAJOR}.x (convert it with "
            "LeRobot's dataset conversion script first)"
        )
    if not isinstance(info["features"], dict) or not all(isinstance(f, dict) for f in info["features"].values()):
        raise DatasetFileError(f"dataset {root}: meta/info.json 'features' is not an object of feature objects")
    fps = info["fps"]
    if isinstance(fps, bool) or not isinstance(fps, int | float) or not math.isfinite(fps) or fps <= 0:
        raise DatasetFileError(f"dataset {root}: meta/info.json fps is {fps!r}, not a positive frame rate")
    for key in ("total_episodes", "total_frames", "total_tasks"):
        if key in info and (not isinstance(info[key], int) or isinstance(info[key], bool) or info[key] < 0):
            raise DatasetFileError(f"dataset {root}: meta/info.json {key} is {info[key]!r}, not a count")
    return info


def depth_keys(info: dict[str, Any]) -> list[str]:
    """Features of `info` LeRobot treats as depth maps."""
    keys = []
    for key, feature in info["features"].items():
        extra = feature.get("info") or {}
        if extra.get("is_depth_map") or extra.get("video.is_depth_map"):
            keys.append(key)
    return keys


def stored_depth_unit(info: dict[str, Any], root: Path) -> str:
    """The unit the dataset's depth features are stored in ('m' when it has none, or none records a unit)."""
    units = {(info["features"][k].get("info") or {}).get("depth_unit") for k in depth_keys(info)} - {None}
    if len(units) > 1:
        raise DatasetFileError(
            f"dataset {root}: depth features are stored in different units {sorted(units)}; travdata reads "
            "datasets whose depth features share one unit"
        )
    unit = units.pop() if units else "m"
    if unit not in DEPTH_UNITS:
        raise DatasetFileError(f"dataset {root}: unknown depth unit {unit!r} in meta/info.json; expected m or mm")
    return unit


def check_local_dataset(root: str | Path, check_videos: bool = True) -> dict[str, Any]:
    """Check that `root` holds a complete, readable LeRobot v3 dataset; returns its meta/info.json.

    Raises DatasetFileError (one line naming the dataset and the file) for: no folder or no meta/info.json,
    info.json unreadable or not v3, no episodes, a missing or unreadable (e.g. truncated) parquet file, a frame
    count that disagrees with info.json, and a data or video file that an episode names but that is missing,
    empty or (videos, with `check_videos`) unreadable or shorter than its episodes. Reads parquet footers, the
    episode table and, with `check_videos`, the videos' packets (one read of each file, no decoding); never frames.
    """
    import pyarrow.parquet as pq

    root = Path(root)
    info = read_info(root)
    if info["total_episodes"] < 1:
        raise DatasetFileError(f"dataset {root} has no episodes (meta/info.json total_episodes is 0)")
    if info.get("total_tasks", 1) > 0:
        _parquet_rows(root, root / "meta" / "tasks.parquet")
    episode_files = sorted((root / "meta" / "episodes").glob("*/*.parquet"))
    data_files = sorted((root / "data").glob("*/*.parquet"))
    if not episode_files:
        raise DatasetFileError(f"dataset {root}: meta/episodes/ holds no parquet file (the episode table is missing)")
    if not data_files:
        raise DatasetFileError(f"dataset {root}: data/ holds no parquet file (the frames' table is missing)")
    rows = sum(_parquet_rows(root, path) for path in data_files)
    if rows != info["total_frames"]:
        raise DatasetFileError(
            f"dataset {root}: data/ holds {rows} frames but meta/info.json says {info['total_frames']} "
            "(a data file is missing or was cut short)"
        )
    video_keys = [k for k, f in info["features"].items() if f.get("dtype") == "video"]
    wanted = ["episode_index", "data/chunk_index", "data/file_index"]
    wanted += [f"videos/{k}/{part}" for k in video_keys for part in ("chunk_index", "file_index", "to_timestamp")]
    episodes = 0
    videos: dict[Path, tuple[float, str]] = {}  # video file -> (latest episode end in it, what it is)
    for path in episode_files:
        _parquet_rows(root, path)
        try:
            table = pq.read_table(path, columns=wanted)
        except (OSError, ValueError, KeyError) as exc:  # pyarrow: ArrowInvalid (a ValueError), OSError
            raise DatasetFileError(
                f"dataset {root}: {path.relative_to(root)} lacks the episode columns LeRobot needs ({exc})"
            ) from exc
        episodes += table.num_rows
        for row in table.to_pylist():
            _check_named_file(root, info["data_path"], row, "data", {}, f"episode {row['episode_index']}'s data",
                              videos)
            for key in video_keys:  # LeRobot goes to the Hub for a missing one even if no frame is read
                _check_named_file(root, info.get("video_path") or "", row, f"videos/{key}", {"video_key": key},
                                  f"the {key} video", videos)
    if episodes != info["total_episodes"]:
        raise DatasetFileError(
            f"dataset {root}: meta/episodes/ lists {episodes} episodes but meta/info.json says "
            f"{info['total_episodes']}"
        )
    for path, (end_s, what) in videos.items() if check_videos else ():
        _check_video(root, path, what, end_s, float(info["fps"]))
    return info


def _parquet_rows(root: Path, path: Path) -> int:
    """Rows of the parquet file `path` (its footer only); DatasetFileError when it is missing or unreadable."""
    import pyarrow.parquet as pq

    rel = path.relative_to(root)
    if not path.is_file():
        raise DatasetFileError(f"dataset {root}: {rel} is missing")
    try:
        return pq.read_metadata(path).num_rows
    except (OSError, ValueError) as exc:  # ArrowInvalid ("magic bytes not found") is a ValueError
        raise DatasetFileError(f"dataset {root}: {rel} is not a readable parquet file (truncated?): {exc}") from exc


def _check_named_file(
    root: Path, template: str, row: dict, prefix: str, extra: dict, what: str, videos: dict[Path, tuple[float, str]]
) -> None:
    chunk, index = row.get(f"{prefix}/chunk_index"), row.get(f"{prefix}/file_index")
    if chunk is None or index is None:
        raise DatasetFileError(f"dataset {root}: meta/episodes/ does not say where {what} is stored")
    try:
        rel = template.format(chunk_index=int(chunk), file_index=int(index), **extra)
    except (KeyError, IndexError, ValueError) as exc:
        raise DatasetFileError(f"dataset {root}: meta/info.json path template {template!r} is invalid") from exc
    path = root / rel
    if not path.is_file():
        raise DatasetFileError(f"dataset {root}: {rel} ({what}) is missing")
    if path.stat().st_size == 0:
        raise DatasetFileError(f"dataset {root}: {rel} ({what}) is empty")
    if prefix.startswith("videos/"):
        end_s = float(row.get(f"{prefix}/to_timestamp") or 0.0)
        videos[path] = (max(end_s, videos[path][0]), videos[path][1]) if path in videos else (end_s, what)


def _check_video(root: Path, path: Path, what: str, end_s: float, fps: float) -> None:
    """Read the file's packets (no decoding) and require them to reach `end_s`, the last episode's end in it.

    A truncated MP4 fails either way: without its index (written last) it does not open; with the index in
    front (faststart) its packets stop early. Costs one read of the file, far less than decoding it.
    """
    import av
    import av.logging

    rel = path.relative_to(root)
    level = av.logging.get_level()
    # libav would print its own notes on a damaged file ("partial file") beside travdata's one line: silence
    # it for the check. PyAV cannot report whether libav's printer was on, so a None level stays silent after.
    av.logging.set_level(None)
    try:
        with av.open(str(path)) as container:
            if not container.streams.video:
                raise DatasetFileError(f"dataset {root}: {rel} ({what}) holds no video stream")
            stream = container.streams.video[0]
            reached_s = 0.0
            for packet in container.demux(stream):
                if packet.size and packet.pts is not None:
                    reached_s = max(reached_s, float((packet.pts + (packet.duration or 0)) * stream.time_base))
    except (av.FFmpegError, OSError, ValueError) as exc:
        raise DatasetFileError(f"dataset {root}: {rel} ({what}) is not a readable video (truncated?): {exc}") from exc
    finally:
        if level is not None:
            av.logging.set_level(level)
    if reached_s < end_s - 0.5 / fps:
        raise DatasetFileError(
            f"dataset {root}: {rel} ({what}) ends at {reached_s:.2f} s but its episodes need {end_s:.2f} s "
            "(truncated?)"
        )


__all__ = [
    "CODEBASE_MAJOR",
    "DEPTH_UNITS",
    "INFO_FILE",
    "REPO_ID",
    "check_local_dataset",
    "depth_keys",
    "hub_offline",
    "read_info",
    "stored_depth_unit",
]
