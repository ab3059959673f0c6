"""Relabel a LeRobot v3.0 dataset with traversability and planner rewards into a NEW dataset.

The input is never touched: it is opened through the dataset facade `travdata.io.dataset.LocalDataset`
(checked first, so a damaged dataset is one error line; offline; rows by episode, then frame);
`travdata.io.dataset.edit.copy_with_features` writes the copy into a temporary sibling folder with LeRobot's
own `modify_features` (data rewritten with the added columns, videos copied file by file without re-encoding,
episode metadata copied), `write_dataset_stats` recomputes every statistic from the copy's files in their
stored units, travdata records the estimator's checksum and settings in ``meta/travdata_relabel.json``, and
only then is the folder renamed to `out` (an existing dataset at `out`, with --overwrite, is replaced only at
that point). Any failure removes the temporary folders, and any parent folder the write created, so no partial
output is left.

Added per-frame features: traversability.{cost, value, sigma, track, weight}, reward.{goal, fov, terrain},
next.reward, next.done, next.truncated (the reward and end flags of each 5 Hz step as `travdata.label.rewards`
defines them: the function the simulator's planner environment scores its steps with). Labels from an earlier
relabel are replaced.
"""

from __future__ import annotations

import json
import os
import shutil
import time
import uuid
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from travdata.errors import ConfigError, FeatureSpecError, TravdataError
from travdata.io import features as F
from travdata.io.dataset import TRAVDATA_META_FILE, LocalDataset
from travdata.io.dataset.edit import copy_with_features, write_dataset_stats
from travdata.io.output_dir import check_output_dir, make_parents, remove_empty, remove_stale_staging, replace_folder
from travdata.io.provenance import PROVENANCE_KEY, current_provenance
from travdata.label.compose import Traversability
from travdata.label.estimator_file import INFERENCE_MODES, MAX_SEED, LoadedEstimator, check_passes
from travdata.label.estimators import WindowedCost, check_features, make_estimator
from travdata.label.rewards import REWARD_WIDTHS, RewardWeights, check_offline_weights, planner_rewards

TRAV_FEATURES = {
    F.TRAV_COST: "cost",
    F.TRAV_VALUE: "value",
    F.TRAV_SIGMA: "sigma",
    F.TRAV_TRACK: "track",
    F.TRAV_WEIGHT: "weight",
}
"""Dataset feature -> Traversability field."""
REWARD_TERM_FEATURES = (F.REWARD_GOAL, F.REWARD_FOV, F.REWARD_TERRAIN, F.NEXT_REWARD)
DONE_FEATURE = F.NEXT_DONE
TRUNCATED_FEATURE = F.NEXT_TRUNCATED
FLAG_FEATURES = (DONE_FEATURE, TRUNCATED_FEATURE)
"""Boolean end flags: the step from frame t terminates the episode, or cuts it without terminating."""
ADDED_FEATURES = (*TRAV_FEATURES, *REWARD_TERM_FEATURES, *FLAG_FEATURES)
"""Every feature a relabel adds (and replaces when relabelling again)."""
RECORD_FILE = "meta/travdata_relabel.json"
"""Where the estimator checksum, settings and reward weights are recorded inside the output dataset."""
CONVERSION_RECORD = TRAVDATA_META_FILE
"""The converter's provenance record; copied from the input when it has one."""


@dataclass(frozen=True)
class RelabelSettings:
    """Overrides of the estimator file's inference settings and the reward weights."""

    weights: RewardWeights = field(default_factory=RewardWeights)
    """The planner reward's weights (the paper's by default; no collision term offline)."""
    inference: str | None = None
    """naive | trunk_once | closed_form; None uses the estimator file's."""
    passes: int | None = None
    """MC-dropout passes n, MIN_PASSES..MAX_PASSES; None uses the estimator file's."""
    seed: int | None = None
    """Seed of the dropout masks, 0..2^63-1; None uses the estimator file's."""

    def __post_init__(self) -> None:
        check_offline_weights(self.weights)
        if self.inference is not None and self.inference not in INFERENCE_MODES:
            raise ConfigError(f"--inference {self.inference!r} is not one of {', '.join(INFERENCE_MODES)}")
        if self.passes is not None:
            check_passes(self.passes, "--passes")
        if self.seed is not None and not 0 <= self.seed <= MAX_SEED:
            raise ConfigError(f"--seed must be in [0, 2^63 - 1], got {self.seed}")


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
    overwrite: bool = False,
) -> RelabelReport:
    """Write `out`, a relabelled copy of the LeRobot dataset at `src`; returns a report.

    `out` follows travdata's output rule (`check_output_dir`): never the input, inside it or around it; an
    existing `out` is replaced only with `overwrite` and only when it is a dataset, and only once the new copy
    is complete (it is written beside `out` and renamed). Raises ConfigError for a refused `out`,
    DatasetFileError for a damaged input, FeatureSpecError when the dataset lacks what the estimator or the
    reward needs (all problems at once) or holds non-finite values, all before anything is written.
    """
    t0 = time.perf_counter()
    # The estimator file counts as an input too: --overwrite must not replace a dataset folder that holds it.
    check_output_dir(Path(out), inputs=[Path(src), estimator.path], overwrite=overwrite, what="--out")
    src, out = Path(src).resolve(), Path(out).absolute()
    dataset = LocalDataset(src)
    # the dataset's feature table binds by-name critic inputs (joint order, components) to this dataset's columns
    est = make_estimator(estimator.estimator, settings.inference, settings.passes, settings.seed,
                         features=dataset.features)
    shapes = {k: tuple(v["shape"]) for k, v in dataset.features.items()}
    requirements = dict(est.requirements())
    for name, width in REWARD_WIDTHS.items():
        requirements.setdefault(name, width)
    check_features(requirements, shapes, f"dataset {src}")

    # names the feature table has but no column holds (none today) are left out, as check_features allows
    columns = dataset.columns([n for n in requirements if n in dataset.column_names])
    episode = dataset.episode_index
    _check_finite(columns, episode, src)
    trav = est.estimate(columns, episode, dataset.fps)
    rewards = planner_rewards(columns, episode, trav.cost, settings.weights, dataset.fps)
    values = _feature_values(trav, rewards)

    add = {
        name: (arr, {"dtype": "bool" if name in FLAG_FEATURES else "float32", "shape": [1], "names": None})
        for name, arr in values.items()
    }
    remove = [name for name in ADDED_FEATURES if name in dataset.features]
    # Staging names as the converter's (`.<name>.partial-<pid>-<random>`), so a killed run's are found and removed
    # by the next write to `out`; the moved-aside old dataset (`.old-`) is the user's data and never removed so.
    remove_stale_staging(out)
    tag = f"{os.getpid()}-{uuid.uuid4().hex[:8]}"
    tmp = out.parent / f".{out.name}.partial-{tag}"
    stage = out.parent / f".{out.name}.partial-{tag}-stage"
    created = make_parents(out.parent)
    done = False
    try:
        try:  # labels from an earlier relabel are replaced (dropped in the `stage` copy first)
            copy_with_features(dataset, tmp, add, replace=remove, stage=stage)
        except ValueError as exc:
            raise TravdataError(f"LeRobot refused to write the relabelled copy of {src} into {tmp}: {exc}") from exc
        write_dataset_stats(tmp, source=src)
        record = _record(src, estimator, est, settings, trav, values)
        (tmp / RECORD_FILE).write_text(json.dumps(record, indent=2, sort_keys=True))
        if (src / CONVERSION_RECORD).is_file():  # keep the conversion's provenance with the data it describes
            shutil.copyfile(src / CONVERSION_RECORD, tmp / CONVERSION_RECORD)
        _replace(tmp, out, out.parent / f".{out.name}.old-{tag}")
        done = True
    finally:
        for folder in (tmp, stage):
            if folder.exists():
                shutil.rmtree(folder)
        if not done:
            remove_empty(created)
    return RelabelReport(out, len(episode), int(np.unique(episode).size), time.perf_counter() - t0, record)


def _feature_values(trav: Traversability, rewards: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    out = {name: np.asarray(getattr(trav, attr), np.float32) for name, attr in TRAV_FEATURES.items()}
    for name in REWARD_TERM_FEATURES:
        out[name] = np.asarray(rewards[name], np.float32)
    for name in FLAG_FEATURES:
        out[name] = np.asarray(rewards[name], bool)
    for name, arr in out.items():
        if name not in FLAG_FEATURES and not np.all(np.isfinite(arr)):
            raise FeatureSpecError(
                f"{name} has {int((~np.isfinite(arr)).sum())} non-finite values; check the dataset's inputs for NaN"
            )
    return out


def _check_finite(columns: Mapping[str, np.ndarray], episode: np.ndarray, src: Path) -> None:
    """FeatureSpecError naming the feature, how many values and where the first one is, for NaN or inf inputs."""
    for name, values in columns.items():
        bad = ~np.isfinite(np.asarray(values, np.float64).reshape(len(values), -1)).all(axis=1)
        if bad.any():
            row = int(np.flatnonzero(bad)[0])
            ep = int(episode[row])
            frame = row - int(np.flatnonzero(episode == ep)[0])
            raise FeatureSpecError(
                f"dataset {src}: feature {name!r} is NaN or infinite in {int(bad.sum())} of {len(bad)} frames "
                f"(first: episode {ep}, frame {frame}); relabelling needs finite inputs: fix or drop those frames "
                "and convert again"
            )


def _replace(tmp: Path, out: Path, old: Path) -> None:
    """Rename the finished copy `tmp` to `out`; an existing `out` (a dataset, checked) is moved aside first and
    removed only after the rename, and put back if the rename fails."""
    replace_folder(tmp, out, old)
    if old.exists():
        shutil.rmtree(old)


def _record(src: Path, loaded: LoadedEstimator, est, settings: RelabelSettings, trav, values) -> dict:
    est_settings: dict = {"method": est.method, "cost_window_s": loaded.estimator.cost_window_s}
    inner = est.inner if isinstance(est, WindowedCost) else est
    if inner.method == "value":
        est_settings.update(inference=inner.inference, passes=inner.passes, seed=inner.seed)
    provenance = current_provenance().to_dict()
    return {
        "travdata_version": provenance["travdata_version"],
        PROVENANCE_KEY: provenance,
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


__all__ = [
    "ADDED_FEATURES",
    "RECORD_FILE",
    "TRAV_FEATURES",
    "RelabelReport",
    "RelabelSettings",
    "relabel_dataset",
]
