"""History stacks of per-frame embeddings, episode by episode, as the simulator's observation builds them."""

from __future__ import annotations

import numpy as np

from travdata.errors import FeatureSpecError


def episode_runs(episode_index: np.ndarray) -> list[np.ndarray]:
    """Row positions of each episode, for rows already sorted by episode then frame."""
    starts = np.flatnonzero(np.diff(episode_index, prepend=episode_index[:1] - 1))
    return np.split(np.arange(len(episode_index)), starts[1:])


def history_embeddings(
    per_frame: np.ndarray, episode_index: np.ndarray, frame_index: np.ndarray, history: int
) -> np.ndarray:
    """Stack each frame's embedding with those of the `history - 1` frames before it in its episode.

    per_frame (N, E) -> (N, history * E) float32, oldest first, newest last; before an episode's first
    frame the first frame repeats, as travdata.sim's ObservationBuilder fills its history at reset. Rows
    keep the input order; "before" is by position within the episode sorted by `frame_index`, so an
    episode whose frames do not start at 0 never reads another episode's rows.
    """
    if history < 1:
        raise FeatureSpecError(f"history must be >= 1, got {history}")
    order = np.lexsort((frame_index, episode_index))
    dim = per_frame.shape[1]
    out = np.empty((len(per_frame), history * dim), np.float32)
    for run in episode_runs(episode_index[order]):
        rows = order[run]
        emb = per_frame[rows]
        for lag in range(history):
            src = np.maximum(np.arange(len(rows)) - (history - 1 - lag), 0)
            out[rows, lag * dim : (lag + 1) * dim] = emb[src]
    return out


__all__ = ["episode_runs", "history_embeddings"]
