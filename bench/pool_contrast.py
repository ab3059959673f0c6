"""How well a relabelled dataset's traversability cost T separates pool frames from grass frames.

Run: ``.venv/bin/python bench/pool_contrast.py DATASET [DATASET ...]`` on datasets written by
``travdata relabel rewards`` from simulated logs (they carry the simulator's ``ground_truth.on_pool``). Prints,
per dataset and column (T and its parts), the mean on pool frames, the mean on grass, their difference and the
AUROC of the column as a pool detector (the chance that a random pool frame scores above a random grass frame;
ties count half). Nothing is asserted.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

COLUMNS = ("traversability.cost", "traversability.value", "traversability.track", "traversability.sigma")


def auroc(scores: np.ndarray, positive: np.ndarray) -> float:
    """Area under the ROC curve of `scores` (N,) for the boolean labels `positive` (N,) (Mann-Whitney U)."""
    scores = np.asarray(scores, dtype=np.float64)
    positive = np.asarray(positive, dtype=bool)
    n_pos, n_neg = int(positive.sum()), int((~positive).sum())
    if n_pos == 0 or n_neg == 0:
        return float("nan")
    order = np.argsort(scores, kind="mergesort")
    ranks = np.empty(len(scores))
    sorted_scores = scores[order]
    i = 0
    while i < len(scores):  # average ranks over ties
        j = i
        while j + 1 < len(scores) and sorted_scores[j + 1] == sorted_scores[i]:
            j += 1
        ranks[order[i : j + 1]] = 0.5 * (i + j) + 1.0
        i = j + 1
    return float((ranks[positive].sum() - n_pos * (n_pos + 1) / 2) / (n_pos * n_neg))


def contrast(dataset: Path) -> dict[str, dict[str, float]]:
    """Column -> {pool, grass, difference, auroc, pool_frames, grass_frames} for one relabelled dataset."""
    import pandas as pd

    frames = pd.concat([pd.read_parquet(p) for p in sorted(Path(dataset).glob("data/*/*.parquet"))])
    on_pool = np.asarray([bool(np.ravel(v)[0]) for v in frames["ground_truth.on_pool"]])
    out = {}
    for column in COLUMNS:
        if column not in frames:
            continue
        values = np.asarray([float(np.ravel(v)[0]) for v in frames[column]])
        out[column] = {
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
    print("dataset  column  pool  grass  difference  AUROC  (pool / grass frames)")
    for ds in args.datasets:
        for column, r in contrast(ds).items():
            print(
                f"{ds}  {column}  {r['pool']:.3f}  {r['grass']:.3f}  {r['difference']:+.3f}  {r['auroc']:.3f}  "
                f"({r['pool_frames']} / {r['grass_frames']})"
            )


if __name__ == "__main__":
    main()
