"""Composition of the traversability cost T exactly as the paper's Eq. (trav_eq), and the tracking error.

    T_value = V_flat(g) - mean_i V_terrain^(i)(o | g)
    T_track = || v_cmd,xy - v_meas,xy ||_2
    w1      = clip(a - b * sigma, 0, 1),   sigma = std_i V_terrain^(i)(o | g)
    T       = w1 * T_value + (1 - w1) * T_track

The paper's equation writes Var for the uncertainty while its text and Fig. 3 use the standard deviation sigma;
travdata follows the text (sigma), as the issue asks. Numpy only, so the baselines need no torch.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from travdata.errors import EstimatorError, FeatureSpecError
from travdata.io import features as F


@dataclass(frozen=True)
class TrackSpec:
    """How T_track is computed: the L2 norm of (command - measured) over the chosen components."""

    command: str = F.ACTION
    """Feature holding the commanded body velocity (vx, vy, yaw rate)."""
    measured: str = F.VELOCITY
    """Feature holding the measured body velocity, same layout."""
    components: tuple[int, ...] = (0, 1)
    """Indices compared (0, 1 = planar vx, vy as the paper's ||q_d[x,y] - q[x,y]||)."""

    def __post_init__(self) -> None:
        if not self.components or any(c < 0 for c in self.components):
            raise EstimatorError(f"T_track components must be non-negative indices, got {self.components}")

    def to_dict(self) -> dict:
        """JSON-ready form for the estimator header."""
        return {
            "command": self.command,
            "measured": self.measured,
            "components": list(self.components),
            "norm": "l2",
        }

    @classmethod
    def from_dict(cls, data: Mapping) -> TrackSpec:
        """Inverse of to_dict."""
        return cls(str(data["command"]), str(data["measured"]), tuple(int(c) for c in data["components"]))

    def compute(self, columns: Mapping[str, np.ndarray]) -> np.ndarray:
        """T_track (N,) float64 from dataset columns; FeatureSpecError when a feature is missing or too narrow."""
        out = []
        for name in (self.command, self.measured):
            if name not in columns:
                raise FeatureSpecError(
                    f"T_track needs feature {name!r}, which the data lacks (present: {', '.join(sorted(columns))})"
                )
            arr = np.asarray(columns[name], dtype=np.float64)
            arr = arr.reshape(arr.shape[0], -1)
            need = max(self.components) + 1
            if arr.shape[1] < need:
                raise FeatureSpecError(
                    f"T_track reads components {list(self.components)} of {name!r}: expected at least {need} "
                    f"values per frame, found shape {arr.shape[1:]}"
                )
            out.append(arr[:, list(self.components)])
        return np.linalg.norm(out[0] - out[1], axis=1)


@dataclass(frozen=True)
class Gains:
    """The trust gains of w1 = clip(a - b * sigma, 0, 1); the paper requires a, b > 0."""

    a: float = 1.0
    b: float = 1.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.a) and math.isfinite(self.b) and self.a > 0 and self.b > 0):
            raise EstimatorError(
                f"gains a and b must be finite and positive (paper, Eq. trav_eq), got a={self.a}, b={self.b}"
            )


@dataclass(frozen=True)
class Traversability:
    """Per-frame estimator outputs, float64 (N,) each; the names match the relabelled dataset's features."""

    cost: np.ndarray
    """T."""
    value: np.ndarray
    """T_value (the value-based or SysID-based term)."""
    sigma: np.ndarray
    """Uncertainty of V_terrain (0 where the method has none)."""
    track: np.ndarray
    """T_track."""
    weight: np.ndarray
    """w1 in [0, 1]."""
    extra: dict[str, np.ndarray] = field(default_factory=dict)
    """Method-specific diagnostics (e.g. V_flat, mean V_terrain, friction estimate)."""


def compose(
    v_flat: np.ndarray, v_terrain_mean: np.ndarray, sigma: np.ndarray, t_track: np.ndarray, gains: Gains
) -> Traversability:
    """T and its parts from V_flat(g), mean and std of V_terrain and T_track, all (N,)."""
    t_value = np.asarray(v_flat, np.float64) - np.asarray(v_terrain_mean, np.float64)
    sigma = np.asarray(sigma, np.float64)
    w1 = np.clip(gains.a - gains.b * sigma, 0.0, 1.0)
    t_track = np.asarray(t_track, np.float64)
    cost = w1 * t_value + (1.0 - w1) * t_track
    return Traversability(
        cost=cost,
        value=t_value,
        sigma=sigma,
        track=t_track,
        weight=w1,
        extra={"v_flat": np.asarray(v_flat, np.float64), "v_terrain": np.asarray(v_terrain_mean, np.float64)},
    )


__all__ = ["Gains", "TrackSpec", "Traversability", "compose"]
