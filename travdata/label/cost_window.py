"""T averaged over the last gait cycle: a causal, per-episode window mean of an estimator's per-frame cost.

A one-frame critic's value depends on where in its gait the robot is when a frame is taken. The simulated trot's
period (0.4 s) is exactly two 5 Hz frames, so recorded frames always sample the same two instants of the gait
(the stance switches), and the per-frame T carries a phase error (consecutive grass frames differ by ~0.3 in T
on average, a third of the pool contrast; README, "Traversability and rewards"). The mean over the frames of the
last `window_s` seconds (one gait period: every phase of the cycle weighted alike) removes that error at the price
of half a window of extra lag.

The window is causal (frame t and the frames before it in the same episode; an episode's first frames average
what they have), so the online reward computes it from the frames it has seen, exactly as the relabel does.
Only T (`cost`) is averaged; T_value, T_track, sigma and w1 stay per frame, as diagnostics
(`travdata.label.estimators.WindowedCost` applies it to any estimator).
"""

from __future__ import annotations

import math

import numpy as np

from travdata.errors import EstimatorError


def window_frames(window_s: float, fps: float) -> int:
    """Frames in a window of `window_s` seconds at `fps` (at least 1: 0 s means the frame itself)."""
    if not (math.isfinite(window_s) and window_s >= 0):
        raise EstimatorError(f"the cost window must be a finite number of seconds >= 0, got {window_s}")
    if not (math.isfinite(fps) and fps > 0):
        raise EstimatorError(f"the cost window needs a positive frame rate, got {fps}")
    return max(1, round(window_s * fps))


def causal_window_mean(values: np.ndarray, episode: np.ndarray, frames: int) -> np.ndarray:
    """Mean of `values` (N,) over each frame and up to `frames - 1` frames before it in the same episode.

    Rows must be in time order within each episode (as a dataset stores them); float64 (N,).
    """
    values = np.asarray(values, np.float64)
    episode = np.asarray(episode)
    if values.shape != episode.shape or values.ndim != 1:
        raise EstimatorError(f"values {values.shape} and episode {episode.shape} must both be (N,)")
    if frames < 1:
        raise EstimatorError(f"a window needs at least one frame, got {frames}")
    out = np.empty_like(values)
    starts = np.flatnonzero(np.r_[True, episode[1:] != episode[:-1]])
    for start, end in zip(starts, np.r_[starts[1:], len(values)], strict=True):
        run = np.cumsum(np.r_[0.0, values[start:end]])
        idx = np.arange(1, end - start + 1)
        lo = np.maximum(idx - frames, 0)
        out[start:end] = (run[idx] - run[lo]) / (idx - lo)
    return out


__all__ = ["causal_window_mean", "window_frames"]
