"""The locomotion critic's input, built from dataset features by an ordered, declarative spec.

The simulator computes its critic input with this module and the traversability estimator rebuilds the same
input from a LeRobot dataset with it, so a critic trained in one place reads the same numbers in the other.
The default layout follows legged_gym's proprioceptive observation order:

    base angular velocity (3) | projected gravity (3) | command (3) | joint positions - default (12) |
    joint velocities (12) | last joint targets - default (12) | gait phase as (sin, cos) (2)   -> 47 values

Each entry computes ``(transform(feature) + offset) * scale`` element-wise.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from travdata.errors import FeatureSpecError
from travdata.io import features as F

TRANSFORMS = ("identity", "projected_gravity", "sin_cos")
"""identity: the feature as is; projected_gravity: quaternion (x, y, z, w) -> gravity direction in the body
frame (3); sin_cos: phase in [0, 1) -> (sin 2 pi p, cos 2 pi p)."""


@dataclass(frozen=True)
class CriticInputEntry:
    """One slice of the critic input: which feature, how it is transformed, and its offset and scale."""

    feature: str
    transform: str = "identity"
    size: int = 0
    """Number of values this entry contributes after the transform (checked against the data)."""
    offset: tuple[float, ...] = ()
    """Added after the transform; empty means zero. One value or `size` values."""
    scale: tuple[float, ...] = ()
    """Multiplied after the offset; empty means one. One value or `size` values."""

    def __post_init__(self) -> None:
        if self.transform not in TRANSFORMS:
            raise FeatureSpecError(
                f"critic input entry {self.feature!r}: unknown transform {self.transform!r}; "
                f"expected one of {TRANSFORMS}"
            )
        if self.size <= 0:
            raise FeatureSpecError(f"critic input entry {self.feature!r}: size must be positive, got {self.size}")
        for name, values in (("offset", self.offset), ("scale", self.scale)):
            if len(values) not in (0, 1, self.size):
                raise FeatureSpecError(
                    f"critic input entry {self.feature!r}: {name} has {len(values)} values, "
                    f"expected 0, 1 or {self.size}"
                )

    def to_dict(self) -> dict:
        """JSON-ready form, as stored in an estimator file's header."""
        return {
            "feature": self.feature,
            "transform": self.transform,
            "size": self.size,
            "offset": list(self.offset),
            "scale": list(self.scale),
        }

    @classmethod
    def from_dict(cls, data: Mapping) -> CriticInputEntry:
        """Inverse of to_dict."""
        return cls(
            feature=str(data["feature"]),
            transform=str(data.get("transform", "identity")),
            size=int(data["size"]),
            offset=tuple(float(v) for v in data.get("offset", ())),
            scale=tuple(float(v) for v in data.get("scale", ())),
        )


@dataclass(frozen=True)
class CriticInputSpec:
    """An ordered list of entries; the critic input is their concatenation."""

    entries: tuple[CriticInputEntry, ...] = field(default_factory=tuple)

    @property
    def size(self) -> int:
        """Length of the critic input vector."""
        return sum(e.size for e in self.entries)

    @property
    def features(self) -> list[str]:
        """Dataset features the spec reads, in order, without repeats."""
        return list(dict.fromkeys(e.feature for e in self.entries))

    def missing(self, available: Sequence[str]) -> list[str]:
        """Features the spec needs that `available` lacks."""
        have = set(available)
        return [f for f in self.features if f not in have]

    def build(self, columns: Mapping[str, np.ndarray]) -> np.ndarray:
        """Critic inputs, float32 (N, size), from feature columns of shape (N, ...) each.

        Raises FeatureSpecError naming the missing features or the expected and found shapes.
        """
        missing = self.missing(list(columns))
        if missing:
            raise FeatureSpecError(
                f"the critic needs features the data lacks: {', '.join(missing)} "
                f"(present: {', '.join(sorted(columns)) or 'none'})"
            )
        parts = []
        n_rows = None
        for entry in self.entries:
            raw = np.asarray(columns[entry.feature], dtype=np.float64)
            raw = raw.reshape(raw.shape[0], -1) if raw.ndim != 1 else raw.reshape(-1, 1)
            if n_rows is None:
                n_rows = raw.shape[0]
            elif raw.shape[0] != n_rows:
                raise FeatureSpecError(
                    f"critic input entry {entry.feature!r} has {raw.shape[0]} rows, expected {n_rows}"
                )
            values = _apply_transform(entry, raw)
            if values.shape[1] != entry.size:
                raise FeatureSpecError(
                    f"critic input entry {entry.feature!r} (transform {entry.transform}) expected "
                    f"{entry.size} values per frame, found {values.shape[1]} (feature shape {raw.shape[1:]})"
                )
            if entry.offset:
                values = values + np.asarray(entry.offset)
            if entry.scale:
                values = values * np.asarray(entry.scale)
            parts.append(values)
        return np.concatenate(parts, axis=1).astype(np.float32)

    def to_list(self) -> list[dict]:
        """JSON-ready form."""
        return [e.to_dict() for e in self.entries]

    @classmethod
    def from_list(cls, data: Sequence[Mapping]) -> CriticInputSpec:
        """Inverse of to_list."""
        return cls(tuple(CriticInputEntry.from_dict(d) for d in data))


def _apply_transform(entry: CriticInputEntry, raw: np.ndarray) -> np.ndarray:
    if entry.transform == "identity":
        return raw
    if entry.transform == "sin_cos":
        if raw.shape[1] != 1:
            raise FeatureSpecError(f"sin_cos needs one value per frame in {entry.feature!r}, found {raw.shape[1]}")
        angle = 2.0 * np.pi * raw[:, 0]
        return np.stack([np.sin(angle), np.cos(angle)], axis=1)
    if raw.shape[1] != 4:
        raise FeatureSpecError(
            f"projected_gravity needs a quaternion (x, y, z, w) in {entry.feature!r}, found {raw.shape[1]} values"
        )
    return projected_gravity(raw)


def projected_gravity(quat_xyzw: np.ndarray) -> np.ndarray:
    """Unit gravity direction (0, 0, -1) expressed in the body frame, (N, 3), for quaternions (N, 4) x, y, z, w."""
    q = quat_xyzw / np.linalg.norm(quat_xyzw, axis=1, keepdims=True)
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    # R^T @ (0, 0, -1): the negated third row of the rotation matrix.
    gx = -(2.0 * (x * z - w * y))
    gy = -(2.0 * (y * z + w * x))
    gz = -(1.0 - 2.0 * (x * x + y * y))
    return np.stack([gx, gy, gz], axis=1)


def default_critic_spec(default_joint_pos: Sequence[float]) -> CriticInputSpec:
    """The legged_gym-ordered 47-value layout for a 12-joint quadruped with the given standing pose (rad)."""
    n_joints = len(default_joint_pos)
    neg_default = tuple(-float(v) for v in default_joint_pos)
    return CriticInputSpec(
        (
            CriticInputEntry(F.IMU_ANGULAR_VELOCITY, size=3, scale=(0.25,)),
            CriticInputEntry(F.IMU_ORIENTATION, transform="projected_gravity", size=3),
            CriticInputEntry(F.ACTION, size=3, scale=(2.0, 2.0, 0.25)),
            CriticInputEntry(F.JOINT_POSITION, size=n_joints, offset=neg_default),
            CriticInputEntry(F.JOINT_VELOCITY, size=n_joints, scale=(0.05,)),
            CriticInputEntry(F.LOCO_JOINT_TARGETS, size=n_joints, offset=neg_default),
            CriticInputEntry(F.LOCO_GAIT_PHASE, transform="sin_cos", size=2),
        )
    )


__all__ = [
    "TRANSFORMS",
    "CriticInputEntry",
    "CriticInputSpec",
    "default_critic_spec",
    "projected_gravity",
]
