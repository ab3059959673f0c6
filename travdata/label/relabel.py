"""Relabel a LeRobot v3.0 dataset with traversability and planner rewards into a NEW dataset.

The input is never touched: LeRobot's own `modify_features` writes the copy into a temporary sibling folder
(data rewritten with the added columns, videos copied file by file without re-encoding, episode metadata
copied), `recompute_stats` refreshes meta/stats.json for every numeric feature, travdata records the
estimator's checksum and settings in ``meta/travdata_relabel.json``, and only then is the folder renamed to
`out`. Any failure removes the temporary folder, so no partial output is left behind.

Added per-frame features: traversability.{cost, value, sigma, track, weight}, reward.{goal, fov, terrain},
next.reward, next.done. Labels from an earlier relabel are replaced.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import time
import uuid
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from travdata.errors import FeatureSpecError, TravdataError
from travdata.label.compose import Traversability
from travdata.label.estimator_file import LoadedEstimator
from travdata.label.estimators import check_features, make_estimator
from travdata.label.rewards import REWARD_WIDTHS, RewardWeights, planner_rewards

TRAV_FEATURES = {
    "traversability.cost": "cost",
    "traversability.value": "value",
    "traversability.sigma": "sigma",
    "traversability.track": "track",
    "traversability.weight": "weight",
}
"""Dataset feature -> Traversability field."""
REWARD_TERM_FEATURES = ("reward.goal", "reward.fov", "reward.terrain", "next.reward")
DONE_FEATURE = "next.done"
ADDED_FEATURES = (*TRAV_FEATURES, *REWARD_TERM_FEATURES, DONE_FEATURE)
"""Every feature a relabel adds (and replaces when relabelling again)."""
RECORD_FILE = "meta/travdata_relabel.json"
"""Where the estimator checksum, settings and reward weights are recorded inside the output dataset."""


@dataclass(frozen=True)
class RelabelSettings:
    """Overrides of the estimator file's inference settings and the reward weights."""

    weights: RewardWeights = field(default_factory=RewardWeights)
    inference: str | None = None
    """naive | trunk_once | closed_form; None uses the estimator file's."""
    passes: int | None = None
    seed: int | None = None


@dataclass(frozen=True)
class RelabelReport:
    """What a relabel wrote."""

    out: Path
    frames: int
    episodes: int
    seconds: float
    record: dict


def relabel_dataset(
    src: str | Path,
    out: str | Path,
    estimator: LoadedEstimator,
    settings: RelabelSettings = RelabelSettings(),
) -> RelabelReport:
    """Write `out`, a relabelled copy of the LeRobot dataset at `src`; returns a report.

    Raises FeatureSpecError when the dataset lacks what the estimator or the reward needs (all problems at
    once), TravdataError when `out` exists or is the input.
    """
    from lerobot.datasets.dataset_tools import modify_features, recompute_stats

    t0 = time.perf_counter()
    src, out = Path(src).resolve(), Path(out).resolve()
    _check_paths(src, out)
    dataset = open_dataset(src)
    est = make_estimator(estimator.estimator, settings.inference, settings.passes, settings.seed)
    shapes = {k: tuple(v["shape"]) for k, v in dataset.meta.features.items()}
    requirements = dict(est.requirements())
    for name, width in REWARD_WIDTHS.items():
        requirements.setdefault(name, width)
    check_features(requirements, shapes, f"dataset {src}")

    columns, episode = read_columns(dataset, list(requirements))
    trav = est.estimate(columns, episode, float(dataset.meta.fps))
    rewards = planner_rewards(columns, episode, trav.cost, settings.weights)
    values = _feature_values(trav, rewards)
    values = {k: v[_file_order(dataset)] for k, v in values.items()}

    add = {
        name: (arr, {"dtype": "bool" if name == DONE_FEATURE else "float32", "shape": [1], "names": None})
        for name, arr in values.items()
    }
    remove = [name for name in ADDED_FEATURES if name in dataset.meta.features]
    tag = uuid.uuid4().hex[:8]
    tmp = out.parent / f".{out.name}.partial-{tag}"
    stage = out.parent / f".{out.name}.stage-{tag}"
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        try:
            if remove:  # LeRobot refuses to add a feature that exists: drop the old labels in a first copy
                dataset = modify_features(dataset, remove_features=remove, output_dir=stage, repo_id="local/stage")
            new = modify_features(dataset, add_features=add, output_dir=tmp, repo_id=f"local/{out.name}")
            recompute_stats(new)
        except ValueError as exc:
            raise TravdataError(f"LeRobot refused to write the relabelled copy of {src} into {tmp}: {exc}") from exc
        record = _record(src, estimator, est, settings, trav, values)
        (tmp / RECORD_FILE).write_text(json.dumps(record, indent=2, sort_keys=True))
        tmp.rename(out)
    finally:
        for folder in (tmp, stage):
            if folder.exists():
                shutil.rmtree(folder)
    return RelabelReport(out, len(episode), int(np.unique(episode).size), time.perf_counter() - t0, record)


def open_dataset(root: str | Path):
    """Open a local LeRobot dataset (parquet and metadata only are read until frames are indexed)."""
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    root = Path(root)
    if not (root / "meta" / "info.json").is_file():
        raise TravdataError(f"{root} is not a LeRobot dataset (no meta/info.json); pass the dataset's root folder")
    return LeRobotDataset(repo_id=f"local/{root.name}", root=root, download_videos=False)


def read_columns(dataset, names: list[str]) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Numeric columns (N, ...) of `names` in the dataset's row order, and the episode index per row (N,)."""
    hf = dataset.hf_dataset
    wanted = [n for n in names if n in hf.column_names]
    table = hf.select_columns([*wanted, "episode_index", "index"]).with_format("numpy")[:]
    index = np.asarray(table["index"])
    order = np.argsort(index, kind="stable")
    cols = {n: np.asarray(table[n])[order] for n in wanted}
    return cols, np.asarray(table["episode_index"])[order]


def _file_order(dataset) -> np.ndarray:
    """Positions (in global-index order) of the rows as LeRobot's writer walks the sorted parquet files."""
    import pyarrow.parquet as pq

    files = sorted((Path(dataset.root) / "data").glob("*/*.parquet"))
    index = np.concatenate([pq.read_table(f, columns=["index"]).column("index").to_numpy() for f in files])
    ranks = np.argsort(np.argsort(index, kind="stable"), kind="stable")
    return ranks


def _feature_values(trav: Traversability, rewards: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    out = {name: np.asarray(getattr(trav, attr), np.float32) for name, attr in TRAV_FEATURES.items()}
    for name in REWARD_TERM_FEATURES:
        out[name] = np.asarray(rewards[name], np.float32)
    out[DONE_FEATURE] = np.asarray(rewards[DONE_FEATURE], bool)
    for name, arr in out.items():
        if name != DONE_FEATURE and not np.all(np.isfinite(arr)):
            raise FeatureSpecError(
                f"{name} has {int((~np.isfinite(arr)).sum())} non-finite values; check the dataset's inputs for NaN"
            )
    return out


def _check_paths(src: Path, out: Path) -> None:
    if out.exists():
        raise TravdataError(f"output {out} already exists; relabel never overwrites, choose a new --out")
    if out == src or src in out.parents:
        raise TravdataError(f"output {out} must not be the input dataset {src} or inside it")


def _record(src: Path, loaded: LoadedEstimator, est, settings: RelabelSettings, trav, values) -> dict:
    from travdata import __version__

    est_settings = {"method": est.method}
    if est.method == "value":
        est_settings.update(inference=est.inference, passes=est.passes, seed=est.seed)
    return {
        "travdata_version": __version__,
        "travdata_commit": _git_commit(),
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "source_dataset": str(src),
        "estimator": {
            "path": str(loaded.path),
            "sha256": loaded.sha256,
            "settings": est_settings,
            "header": loaded.estimator.header(),
        },
        "reward_weights": settings.weights.to_dict(),
        "features_added": list(values),
        "summary": {
            "frames": len(trav.cost),
            "mean_cost": float(np.mean(trav.cost)) if len(trav.cost) else 0.0,
            "mean_sigma": float(np.mean(trav.sigma)) if len(trav.sigma) else 0.0,
            "mean_weight": float(np.mean(trav.weight)) if len(trav.weight) else 0.0,
        },
    }


def _git_commit() -> str | None:
    here = Path(__file__).resolve().parent
    try:
        proc = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=True,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return proc.stdout.strip() or None


__all__ = [
    "ADDED_FEATURES",
    "RECORD_FILE",
    "TRAV_FEATURES",
    "RelabelReport",
    "RelabelSettings",
    "open_dataset",
    "read_columns",
    "relabel_dataset",
]
