"""How much each term of the planner reward contributes in relabelled datasets, on grass and on pools.

Run: ``.venv/bin/python bench/reward_terms.py DATASET [DATASET ...]`` on datasets written by ``travdata relabel
rewards`` (a benchmark's are OUT/stages/relabel-*/dataset). Prints, per dataset and ground (all frames, and grass
/ pool where the simulator's ``ground_truth.on_pool`` is there), the frames, the mean of each weighted term
(weight x ``reward.<term>``, with the paper's offline weights, ``OFFLINE_WEIGHTS``), the mean of ``next.reward``,
the mean T and the share of frames whose T is below zero (where r_terrain = -T pays the planner). Nothing is
asserted. Written to size the grass bonus of the estimator study's reading in the README.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pandas as pd

from travdata.io.planner_reward import OFFLINE_WEIGHTS

TERMS = ("goal", "fov", "terrain")


def scalar_column(frames: pd.DataFrame, name: str) -> np.ndarray:
    """One value per frame of a column that LeRobot stores as a scalar or a length-1 list."""
    return np.asarray([float(np.ravel(v)[0]) for v in frames[name]], dtype=np.float64)


def term_means(frames: pd.DataFrame) -> dict[str, dict[str, float]]:
    """Ground ('all', 'grass', 'pool') -> {frames, <term> (weighted mean), reward, T, T below 0 (share)}."""
    grounds = {"all": np.ones(len(frames), dtype=bool)}
    if "ground_truth.on_pool" in frames:
        on_pool = scalar_column(frames, "ground_truth.on_pool") > 0.5
        grounds.update(grass=~on_pool, pool=on_pool)
    cost = scalar_column(frames, "traversability.cost")
    reward = scalar_column(frames, "next.reward")
    terms = {t: getattr(OFFLINE_WEIGHTS, t) * scalar_column(frames, f"reward.{t}") for t in TERMS}
    out = {}
    for ground, mask in grounds.items():
        if not mask.any():
            continue
        row = {"frames": float(mask.sum())}
        row.update({t: float(v[mask].mean()) for t, v in terms.items()})
        row.update(reward=float(reward[mask].mean()), T=float(cost[mask].mean()),
                   below_zero=float((cost[mask] < 0).mean()))
        out[ground] = row
    return out


def main() -> None:
    """Print the table."""
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("datasets", nargs="+", type=Path)
    args = parser.parse_args()
    print("| dataset | ground | frames | " + " | ".join(f"{getattr(OFFLINE_WEIGHTS, t):g} r_{t}" for t in TERMS)
          + " | r | mean T | T < 0 |")
    print("|---|---|---|" + "---|" * (len(TERMS) + 3))
    for ds in args.datasets:
        parquet = sorted(Path(ds).glob("data/*/*.parquet"))
        if not parquet:
            raise SystemExit(f"reward_terms: {ds}: no data/*/*.parquet (not a LeRobot dataset folder)")
        frames = pd.concat([pd.read_parquet(p) for p in parquet], ignore_index=True)
        for ground, r in term_means(frames).items():
            cells = " | ".join(f"{r[t]:+.3f}" for t in TERMS)
            print(f"| {ds} | {ground} | {r['frames']:.0f} | {cells} | {r['reward']:+.3f} | {r['T']:+.3f} | "
                  f"{r['below_zero']:.0%} |")


if __name__ == "__main__":
    main()
