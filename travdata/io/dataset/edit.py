"""Writing a copy of a dataset with columns added or replaced, and recomputing its statistics in stored units.

LeRobot's `modify_features` writes the copy (data rewritten with the new columns, videos copied file by file
without re-encoding, episode metadata copied); it refuses to add a feature that exists, so replaced columns
are first dropped in a staging copy. `write_dataset_stats` then recomputes every statistic from the copy's
files, because LeRobot's loader rescales depth statistics to the unit it returns frames in and a copy made
through it would store them scaled. These are the LeRobot-internals adjustments of relabelling, kept beside
the converter's (`travdata.io.dataset.writer`).
"""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from travdata.io.dataset.check import REPO_ID, hub_offline
from travdata.io.dataset.reader import LocalDataset


def copy_with_features(
    dataset: LocalDataset,
    out: Path,
    add: Mapping[str, tuple[np.ndarray, dict]],
    replace: Sequence[str] = (),
    stage: Path | None = None,
) -> None:
    """Write a copy of `dataset` at `out` (which must not exist) with the features `add` and without `replace`.

    Args:
        dataset: the source (never modified).
        out: the copy's folder.
        add: feature name -> (values (N, ...) in the facade's row order, LeRobot feature dict).
        replace: existing features to drop first (an `add` feature that exists must be named here).
        stage: folder for the intermediate copy without `replace` (must not exist; the caller removes it).

    The copy's statistics are LeRobot's until `write_dataset_stats` is run on it. Raises what LeRobot raises
    (ValueError for a refused feature); LeRobot reopens each copy, with the Hub off.
    """
    from lerobot.datasets.dataset_tools import modify_features  # heavy (torch): only when a copy is written

    stored = {name: (dataset.to_stored_order(values), feature) for name, (values, feature) in add.items()}
    source = dataset.lerobot()  # depth in the stored unit, so the statistics LeRobot copies are meta/stats.json's
    with hub_offline():  # modify_features reopens each copy it writes as a LeRobotDataset
        if replace:
            if stage is None:
                raise ValueError("copy_with_features needs a stage folder to replace features")
            source = modify_features(source, remove_features=list(replace), output_dir=stage, repo_id=REPO_ID)
        modify_features(source, add_features=stored, output_dir=out, repo_id=REPO_ID)


def write_dataset_stats(root: Path, source: Path | None = None) -> None:
    """Recompute the statistics of the dataset at `root` from its files, in the units they are stored in.

    Every numeric feature's per-episode statistics are computed from the data parquet files and written into
    meta/episodes (where LeRobot's own dataset tools look for them: `delete_episodes` or `split_dataset` keep
    a feature's statistics only if every episode has them); statistics of features the dataset no longer has
    are dropped. meta/stats.json is then the aggregate of the per-episode statistics, videos included (their
    per-episode statistics come with the copied episode table, unchanged, as the frames are). Nothing goes
    through LeRobot's loader, which rescales depth statistics to the unit it returns frames in. A feature that
    some episode has no statistics for keeps the aggregate in `source`'s (default: `root`'s) meta/stats.json.
    """
    # heavy (pandas, pyarrow, LeRobot): only when statistics are written
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq
    from lerobot.datasets.compute_stats import aggregate_stats, compute_episode_stats
    from lerobot.datasets.io_utils import load_stats, write_stats

    features = json.loads((root / "meta" / "info.json").read_text())["features"]
    numeric = [k for k, f in features.items() if f["dtype"] not in ("image", "video", "string", "language")]
    parts: dict[int, dict[str, list[np.ndarray]]] = {}
    for path in sorted((root / "data").glob("*/*.parquet")):
        frame = pd.read_parquet(path, columns=[k for k in numeric if k in pq.read_schema(path).names])
        for ep, rows in frame.groupby("episode_index", sort=True):
            cols = parts.setdefault(int(ep), {})
            for key in rows.columns:
                cols.setdefault(key, []).append(np.stack(rows[key].to_numpy()))
    computed = {
        ep: compute_episode_stats({k: np.concatenate(v) for k, v in cols.items()}, features)
        for ep, cols in parts.items()
    }
    per_episode: dict[int, dict[str, dict[str, np.ndarray]]] = {}
    for path in sorted((root / "meta" / "episodes").glob("*/*.parquet")):
        table = pq.read_table(path)
        eps = [int(e) for e in table.column("episode_index").to_pylist()]
        keep = [
            n for n in table.column_names
            if not n.startswith("stats/") or (_stat_feature(n) in features and _stat_feature(n) not in numeric)
        ]
        table = table.select(keep)
        for ep, row in zip(eps, table.select([n for n in keep if n.startswith("stats/")]).to_pylist(), strict=True):
            stats = per_episode.setdefault(ep, {})
            for name, value in row.items():
                if value is not None:
                    stats.setdefault(_stat_feature(name), {})[name.rsplit("/", 1)[1]] = np.asarray(value)
        for key in numeric:
            for stat in computed[eps[0]][key] if eps and eps[0] in computed else ():
                values = [computed[ep][key][stat].tolist() for ep in eps]
                table = table.append_column(f"stats/{key}/{stat}", pa.array(values))
        pq.write_table(table, path)
    for ep, stats in computed.items():
        per_episode.setdefault(ep, {}).update(stats)
    complete = {k for k in features if all(k in s for s in per_episode.values())}
    totals = aggregate_stats([{k: v for k, v in s.items() if k in complete} for s in per_episode.values()])
    carried = load_stats(source or root) or {}  # read from the file as stored: no unit applied
    totals.update({k: v for k, v in carried.items() if k in features and k not in totals})
    write_stats(totals, root)


def _stat_feature(column: str) -> str:
    """`stats/<feature>/<stat>` -> feature (feature names may hold dots, never slashes)."""
    return column[len("stats/") :].rsplit("/", 1)[0]


__all__ = ["copy_with_features", "write_dataset_stats"]
