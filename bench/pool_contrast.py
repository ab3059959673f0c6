"""How well a relabelled dataset's traversability cost T separates pool frames from grass frames.

Run: ``.venv/bin/python bench/pool_contrast.py DATASET [DATASET ...]`` on datasets written by
``travdata relabel rewards`` from simulated logs (they carry the simulator's ``ground_truth.on_pool``). Prints,
per dataset and column (T, the per-frame T before the estimator's window, and T's parts), the mean on pool
frames, the mean on grass, their difference and the AUROC of the column as a pool detector (the chance that a
random pool frame scores above a random grass frame; ties count half; scipy's Mann-Whitney U / (n_pool n_grass)).
Nothing is asserted.

Two labels of "pool frame": `trunk` (``ground_truth.on_pool``: the trunk's ground projection is over a pool, the
paper's traversability-cost definition and issue 13's target) and `feet` (``ground_truth.friction``, the mean
friction under the four feet, below halfway between grass and the lowest pool friction: at least about half the
feet stand on a pool, which is what a proprioceptive estimator can feel). They differ only near pool edges,
where the trunk is over a pool while the feet are not, or the other way round.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from scipy.stats import mannwhitneyu

COLUMNS = ("traversability.cost", "traversability.value", "traversability.track", "traversability.sigma")
PER_FRAME = "T per frame"
"""w1 T_value + (1 - w1) T_track of each frame: T before the estimator file's window (`cost_window_s`)."""


def auroc(scores: np.ndarray, positive: np.ndarray) -> float:
    """Area under the ROC curve of `scores` (N,) for the boolean labels `positive` (N,) (Mann-Whitney U)."""
    scores = np.asarray(scores, dtype=np.float64)
    positive = np.asarray(positive, dtype=bool)
    n_pos, n_neg = int(positive.sum()), int((~positive).sum())
    if n_pos == 0 or n_neg == 0:
        return float("nan")
    return float(mannwhitneyu(scores[positive], scores[~positive]).statistic / (n_pos * n_neg))


def scalar_column(frames, name: str) -> np.ndarray:
    """A one-value-per-frame feature of `frames` (a parquet table) as float64 (N,)."""
    return np.asarray([float(np.ravel(v)[0]) for v in frames[name]])


def labels(frames) -> dict[str, np.ndarray]:
    """Label name -> boolean pool-frame mask (see the module docstring)."""
    on_pool = scalar_column(frames, "ground_truth.on_pool") > 0.5
    out = {"trunk": on_pool}
    if "ground_truth.friction" in frames:
        friction = scalar_column(frames, "ground_truth.friction")
        grass, pool = float(np.max(friction)), float(np.min(friction))
        out["feet"] = friction < 0.5 * (grass + pool)
    return out


def contrast(dataset: Path) -> dict[tuple[str, str], dict[str, float]]:
    """(label, column) -> {pool, grass, difference, auroc, pool_frames, grass_frames} for one dataset."""
    import pandas as pd

    frames = pd.concat([pd.read_parquet(p) for p in sorted(Path(dataset).glob("data/*/*.parquet"))])
    scalar = {c: scalar_column(frames, c) for c in COLUMNS if c in frames}
    if {"traversability.value", "traversability.track", "traversability.weight"} <= set(frames):
        # T before the estimator's window (traversability.cost is its mean over the file's cost_window_s)
        w1 = scalar_column(frames, "traversability.weight")
        scalar[PER_FRAME] = w1 * scalar["traversability.value"] + (1.0 - w1) * scalar["traversability.track"]
    out = {}
    for label, on_pool in labels(frames).items():
        for column, values in scalar.items():
            out[(label, column)] = {
                "pool": float(values[on_pool].mean()),
                "grass": float(values[~on_pool].mean()),
                "difference": float(values[on_pool].mean() - values[~on_pool].mean()),
                "auroc": auroc(values, on_pool),
                "pool_frames": int(on_pool.sum()),
                "grass_frames": int((~on_pool).sum()),
            }
    return out


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("datasets", nargs="+", type=Path)
    args = parser.parse_args()
    print("dataset  label  column  pool  grass  difference  AUROC  (pool / grass frames)")
    for ds in args.datasets:
        for (label, column), r in contrast(ds).items():
            print(
                f"{ds}  {label}  {column}  {r['pool']:.3f}  {r['grass']:.3f}  {r['difference']:+.3f}  "
                f"{r['auroc']:.3f}  ({r['pool_frames']} / {r['grass_frames']})"
            )


if __name__ == "__main__":
    main()
