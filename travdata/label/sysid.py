"""The paper's "T from SysID" baseline: friction identified from a proprioceptive history, mapped to a cost.

The paper's baseline is a student encoder that identifies foot friction from the robot's I/O history. travdata's
stand-in is a ridge regression from trailing-window statistics of that history to the friction coefficient:

    signal_t   = [critic input o_t (D) | v_cmd,t - v_meas,t (3)]                 (per frame)
    features_t = [mean over the last W frames of signal | std over them]          (2 (D + 3), within an episode)
    mu_hat_t   = w . (features_t - f_mean) / f_std + c                            (ridge regression)
    T_sysid    = clip((mu_ref - mu_hat) / (mu_ref - mu_low), 0, 1)

so a robot believed to stand on nominal ground costs 0 and on the slipperiest ground seen in fitting costs 1.
It is fitted on simulated rollouts with known friction (`travdata estimator fit`), numpy only.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from travdata.errors import EstimatorError


@dataclass(frozen=True)
class SysIdModel:
    """A fitted friction regressor and its cost mapping."""

    weight: np.ndarray
    """(F,) ridge weights on standardised features."""
    bias: float
    feature_mean: np.ndarray
    """(F,)"""
    feature_std: np.ndarray
    """(F,)"""
    window_s: float = 1.0
    """History length in seconds."""
    mu_ref: float = 1.0
    """Nominal friction (cost 0)."""
    mu_low: float = 0.1
    """Friction of the slipperiest ground (cost 1)."""

    def __post_init__(self) -> None:
        if self.weight.shape != self.feature_mean.shape or self.weight.shape != self.feature_std.shape:
            raise EstimatorError(
                f"SysID weight {self.weight.shape}, feature mean {self.feature_mean.shape} and std "
                f"{self.feature_std.shape} must have the same shape"
            )
        if not self.mu_ref > self.mu_low:
            raise EstimatorError(f"SysID needs mu_ref > mu_low, got {self.mu_ref} <= {self.mu_low}")
        if self.window_s <= 0:
            raise EstimatorError(f"SysID window must be positive, got {self.window_s} s")

    def header(self) -> dict:
        """The JSON settings stored in an estimator file (the arrays go to the weights)."""
        return {
            "window_s": self.window_s,
            "mu_ref": self.mu_ref,
            "mu_low": self.mu_low,
            "n_features": len(self.weight),
        }

    def tensors(self) -> dict[str, np.ndarray]:
        """Arrays to store in the estimator file's weights, by name."""
        return {
            "sysid.weight": self.weight.astype(np.float32),
            "sysid.bias": np.array([self.bias], np.float32),
            "sysid.feature_mean": self.feature_mean.astype(np.float32),
            "sysid.feature_std": self.feature_std.astype(np.float32),
        }

    @classmethod
    def from_parts(cls, header: Mapping, tensors: Mapping[str, np.ndarray]) -> SysIdModel:
        """Inverse of header() + tensors()."""
        return cls(
            weight=np.asarray(tensors["sysid.weight"], np.float64),
            bias=float(np.asarray(tensors["sysid.bias"]).reshape(-1)[0]),
            feature_mean=np.asarray(tensors["sysid.feature_mean"], np.float64),
            feature_std=np.asarray(tensors["sysid.feature_std"], np.float64),
            window_s=float(header["window_s"]),
            mu_ref=float(header["mu_ref"]),
            mu_low=float(header["mu_low"]),
        )

    def friction(self, signal: np.ndarray, episode: np.ndarray, fps: float) -> np.ndarray:
        """Friction estimate (N,) from per-frame signals (N, S) sampled at `fps` with episode ids (N,)."""
        feats = history_features(signal, episode, window_frames(self.window_s, fps))
        if feats.shape[1] != self.weight.shape[0]:
            raise EstimatorError(
                f"SysID was fitted on {self.weight.shape[0]} history features, the data gives {feats.shape[1]} "
                f"(signal width {signal.shape[1]}); the critic input spec must match the one used in fitting"
            )
        return (feats - self.feature_mean) / self.feature_std @ self.weight + self.bias

    def cost(self, mu_hat: np.ndarray) -> np.ndarray:
        """T_sysid in [0, 1] (N,) from a friction estimate."""
        return np.clip((self.mu_ref - mu_hat) / (self.mu_ref - self.mu_low), 0.0, 1.0)


def window_frames(window_s: float, fps: float) -> int:
    """Number of frames in a history of window_s seconds at fps (at least 1)."""
    return max(1, round(window_s * fps))


def history_features(signal: np.ndarray, episode: np.ndarray, window: int) -> np.ndarray:
    """Trailing-window mean and std (N, 2 S) of signal (N, S), restarting at every episode boundary.

    Frames near an episode start use the frames available so far (a shorter window).
    """
    x = np.asarray(signal, np.float64)
    ep = np.asarray(episode).reshape(-1)
    if x.ndim != 2 or x.shape[0] != ep.shape[0]:
        raise EstimatorError(f"history signal must be (N, S) with N episode ids, got {x.shape} and {ep.shape}")
    n = x.shape[0]
    idx = np.arange(n)
    starts = np.ones(n, dtype=bool)
    starts[1:] = ep[1:] != ep[:-1]
    ep_start = np.maximum.accumulate(np.where(starts, idx, 0))
    lo = np.maximum(idx - window + 1, ep_start)
    c1 = np.vstack([np.zeros((1, x.shape[1])), np.cumsum(x, axis=0)])
    c2 = np.vstack([np.zeros((1, x.shape[1])), np.cumsum(x * x, axis=0)])
    count = (idx - lo + 1)[:, None].astype(np.float64)
    mean = (c1[idx + 1] - c1[lo]) / count
    var = np.maximum((c2[idx + 1] - c2[lo]) / count - mean * mean, 0.0)
    return np.hstack([mean, np.sqrt(var)])


def fit_sysid(
    signal: np.ndarray,
    friction: np.ndarray,
    episode: np.ndarray,
    fps: float,
    window_s: float = 1.0,
    l2: float = 1e-2,
    mu_ref: float | None = None,
    mu_low: float | None = None,
) -> SysIdModel:
    """Ridge regression of friction (N,) on history features of signal (N, S); mu_ref/mu_low default to the
    largest and smallest friction seen."""
    feats = history_features(signal, episode, window_frames(window_s, fps))
    mu = np.asarray(friction, np.float64).reshape(-1)
    if mu.shape[0] != feats.shape[0]:
        raise EstimatorError(f"SysID fit: {feats.shape[0]} frames of signal but {mu.shape[0]} friction values")
    f_mean = feats.mean(0)
    f_std = feats.std(0)
    constant = f_std < 1e-6  # e.g. a command held fixed in every rollout: no information, and z would explode
    f_std[constant] = 1.0
    z = (feats - f_mean) / f_std
    z[:, constant] = 0.0  # ridge then gives these features weight 0
    bias = float(mu.mean())
    gram = z.T @ z + l2 * z.shape[0] * np.eye(z.shape[1])
    weight = np.linalg.solve(gram, z.T @ (mu - bias))
    return SysIdModel(
        weight=weight,
        bias=bias,
        feature_mean=f_mean,
        feature_std=f_std,
        window_s=window_s,
        mu_ref=float(mu.max()) if mu_ref is None else mu_ref,
        mu_low=float(mu.min()) if mu_low is None else mu_low,
    )


__all__ = ["SysIdModel", "fit_sysid", "history_features", "window_frames"]
