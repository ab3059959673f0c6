"""Shared helpers for converter tests: write a sample log, convert it, load it back with LeRobot."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from travdata.io.convert.convert_log import ConvertOptions
from travdata.io.convert.convert_many import ConversionResult, convert_logs, read_provenance
from travdata.io.convert.mapping import TopicMapping, load_mapping
from travdata.io.convert.sample_log import T0_NS, MessageEdit, SampleLogSpec, write_sample_log
from travdata.io.logs.open_log import group_logs

SUFFIX = {"mcap": ".mcap", "mcap-ros1": ".mcap", "rosbag2": "", "rosbag2-mcap": "", "ros1": ".bag"}


def sample_log(tmp: Path, fmt: str, spec: SampleLogSpec | None = None, name: str = "log",
               compression: str | None = None, edit: MessageEdit | None = None) -> Path:
    """Write the synthetic log in `fmt` under `tmp` and return its path."""
    return write_sample_log(tmp / f"{name}{SUFFIX[fmt]}", fmt, spec or SampleLogSpec(), compression=compression,
                            edit=edit)


def convert(paths: list[Path], out: Path, mapping: TopicMapping | None = None, fps: float = 5.0,
            **kwargs) -> ConversionResult:
    """Convert inline (no worker processes) with the go1 preset unless told otherwise."""
    return convert_logs(group_logs(paths), out, mapping or load_mapping(), ConvertOptions(fps=fps),
                        executor=kwargs.pop("executor", "inline"), **kwargs)


def load(out: Path):
    """The dataset through LeRobot's own loader, depth in metres."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    return LeRobotDataset(f"local/{out.name}", root=out, depth_output_unit="m")


def frame_times_s(out: Path, dataset) -> np.ndarray:
    """Seconds since the sample log's first stamp for every frame, from the recorded episode starts."""
    starts = [s for log in read_provenance(out)["logs"] for s in log["episode_start_ns"]]
    ep = np.asarray(dataset.hf_dataset["episode_index"]).astype(int)
    ts = np.asarray(dataset.hf_dataset["timestamp"], dtype=np.float64)
    return (np.asarray(starts, dtype=np.int64)[ep] - T0_NS) / 1e9 + ts


def column(dataset, key: str) -> np.ndarray:
    """A numeric feature for all frames as (N, ...) float64."""
    values = np.stack([np.asarray(v, dtype=np.float64) for v in dataset.hf_dataset[key]])
    return values.reshape(values.shape[0], -1)
