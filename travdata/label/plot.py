"""Pictures of a relabelled dataset: T over time with its sigma band, and a top-down map coloured by T.

The map is the paper's Fig. 9, second row: every frame's position in the odometry frame, shaded by its
traversability cost (darker = costlier). Matplotlib with the Agg backend, so it runs headless.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from travdata.errors import FeatureSpecError
from travdata.io import features as F
from travdata.io.dataset import LocalDataset

NEEDED = (F.TRAV_COST, F.TRAV_SIGMA, F.TRAV_WEIGHT, F.POSE, F.TIMESTAMP)


def plot_relabelled(dataset_root: str | Path, out_dir: str | Path, episode: int | None = None) -> list[Path]:
    """Write `cost_over_time.png` and `cost_map.png` into out_dir; returns their paths.

    Args:
        dataset_root: a dataset written by `travdata relabel rewards`.
        episode: plot one episode only (None: all, the time axis then runs episode after episode).
    """
    # lazy: matplotlib (~0.9 s) loads, and picks its headless Agg backend, only when a picture is drawn
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dataset = LocalDataset(dataset_root, check_videos=False)  # numeric columns only: videos must exist, unread
    missing = [n for n in NEEDED if n not in dataset.features]
    if missing:
        raise FeatureSpecError(f"{dataset_root} lacks {', '.join(missing)}; run `travdata relabel rewards` on it first")
    cols, ep = dataset.columns(list(NEEDED)), dataset.episode_index
    if episode is not None:
        keep = ep == episode
        if not keep.any():
            raise FeatureSpecError(f"{dataset_root} has no episode {episode} (episodes: {sorted(set(ep.tolist()))})")
        cols = {k: v[keep] for k, v in cols.items()}
        ep = ep[keep]
    cost = cols[F.TRAV_COST].reshape(-1)
    sigma = cols[F.TRAV_SIGMA].reshape(-1)
    pose = cols[F.POSE].reshape(len(cost), -1)
    t = _continuous_time(cols[F.TIMESTAMP].reshape(-1), ep)

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / "cost_over_time.png", out_dir / "cost_map.png"]

    fig, ax = plt.subplots(figsize=(8, 3.2))
    ax.fill_between(t, cost - sigma, cost + sigma, color="tab:red", alpha=0.3, label="T ± σ")
    ax.plot(t, cost, color="black", lw=1.0, label="T")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("traversability cost T")
    ax.legend(loc="upper right")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(paths[0], dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(5.5, 5))
    sc = ax.scatter(pose[:, 0], pose[:, 1], c=cost, cmap="Blues", s=6)
    fig.colorbar(sc, ax=ax, label="T")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("positions coloured by traversability cost")
    fig.tight_layout()
    fig.savefig(paths[1], dpi=120)
    plt.close(fig)
    return paths


def _continuous_time(timestamp: np.ndarray, episode: np.ndarray) -> np.ndarray:
    """Episode timestamps laid end to end, so several episodes share one time axis."""
    out = np.asarray(timestamp, np.float64).copy()
    offset = 0.0
    starts = np.flatnonzero(np.r_[True, episode[1:] != episode[:-1]])
    ends = np.r_[starts[1:], len(out)]
    for s, e in zip(starts, ends, strict=True):
        out[s:e] = out[s:e] - out[s] + offset
        offset = out[e - 1] + (out[1] - out[0] if len(out) > 1 else 1.0)
    return out


__all__ = ["plot_relabelled"]
