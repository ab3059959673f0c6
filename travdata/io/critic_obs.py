"""The locomotion critic's input, built from dataset features by an ordered, declarative spec.

The simulator computes its critic input with this module and the traversability estimator rebuilds the same
input from a LeRobot dataset with it, so a critic trained in one place reads the same numbers in the other.
The default layout follows legged_gym's proprioceptive observation order:

    base angular velocity (3) | projected gravity (3) | command (3) | joint positions - default (12) |
    joint velocities (12) | last joint targets - default (12) | gait phase as (sin, cos) (2)   -> 47 values

Each entry (a block of the input) is computed per frame as

    clip((transform(previous?(select(feature))) + offset) * scale, -clip, clip)     or a constant vector,

where `select` picks components by index or by name (names from the dataset's `meta/info.json`, which is how
joints are put in the critic's order), and `previous` takes the frame before in the same episode (zeros on an
episode's first frame, as legged_gym resets its last actions). Specs that select by name are bound to a
dataset's names (`CriticInputSpec.bind`) before they build anything. Spec files and presets are read by
`travdata.label.critic_spec`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from travdata.errors import FeatureSpecError
from travdata.io import features as F

TRANSFORMS = ("identity", "projected_gravity", "sin_cos")
"""identity: the feature as is; projected_gravity: quaternion (x, y, z, w) -> gravity direction in the body
frame (3); sin_cos: phase in [0, 1) -> (sin 2 pi p, cos 2 pi p)."""
RAW_WIDTH = {"projected_gravity": 4, "sin_cos": 1}
"""Values per frame a transform reads (identity reads as many as it writes)."""
OUT_WIDTH = {"projected_gravity": 3, "sin_cos": 2}
"""Values per frame a transform writes (identity: as many as it reads)."""
UNNAMED = ("error", "in_order")
"""What a by-name `select` does on a feature whose names include none of the listed ones (no names at all, or
placeholders such as the converter's action_0, action_1, ... for a Float32MultiArray): refuse (error), or take
the first len(select) components as already in the listed order (in_order; e.g. a policy's own output vector).
A feature that has some of the listed names but not all is refused either way."""


@dataclass(frozen=True)
class CriticInputEntry:
    """One block of the critic input: which feature (or a constant), which components, transform, offset, scale."""

    feature: str = ""
    """Dataset feature read; empty for a constant block."""
    transform: str = "identity"
    size: int = 0
    """Number of values this entry contributes after the transform (checked against the data)."""
    offset: tuple[float, ...] = ()
    """Added after the transform; empty means zero. One value or `size` values."""
    scale: tuple[float, ...] = ()
    """Multiplied after the offset; empty means one. One value or `size` values."""
    select: tuple[int | str, ...] = ()
    """Components of the feature, in the critic's order, by index (0-based) or by name; empty means all."""
    constant: tuple[float, ...] = ()
    """The block's values when it reads no feature (e.g. a base velocity component a log does not measure)."""
    previous: bool = False
    """Use the previous frame of the same episode (zeros on an episode's first frame)."""
    clip: float | None = None
    """Clip the block's values to [-clip, clip] last (legged_gym's clip_observations); None: no clipping."""
    unnamed: str = "error"
    """See UNNAMED: what a by-name `select` does where the feature has no names."""

    def __post_init__(self) -> None:
        where = f"critic input entry {self.feature or 'constant'!r}"
        if self.transform not in TRANSFORMS:
            raise FeatureSpecError(f"{where}: unknown transform {self.transform!r}; expected one of {TRANSFORMS}")
        if self.size <= 0:
            raise FeatureSpecError(f"{where}: size must be positive, got {self.size}")
        for name, values in (("offset", self.offset), ("scale", self.scale)):
            if len(values) not in (0, 1, self.size):
                raise FeatureSpecError(f"{where}: {name} has {len(values)} values, expected 0, 1 or {self.size}")
        if self.unnamed not in UNNAMED:
            raise FeatureSpecError(f"{where}: unnamed must be one of {UNNAMED}, got {self.unnamed!r}")
        if self.clip is not None and not (math.isfinite(self.clip) and self.clip > 0):
            raise FeatureSpecError(f"{where}: clip must be a finite number > 0 (or absent), got {self.clip}")
        if not self.feature:
            if not self.constant or self.select or self.previous or self.transform != "identity":
                raise FeatureSpecError(
                    "a critic input entry without a feature must give `constant` values and no select, previous "
                    "or transform"
                )
            if len(self.constant) != self.size:
                raise FeatureSpecError(f"{where}: {len(self.constant)} constant values but size {self.size}")
            return
        if self.constant:
            raise FeatureSpecError(f"{where}: give either a feature or constant values, not both")
        if self.select:
            kinds = {isinstance(s, str) for s in self.select}
            if len(kinds) > 1:
                raise FeatureSpecError(f"{where}: select mixes indices and names; use one or the other")
            if any(isinstance(s, bool) or (isinstance(s, int) and s < 0) or s == "" for s in self.select):
                raise FeatureSpecError(f"{where}: select entries must be indices >= 0 or non-empty names")
            if len(set(self.select)) != len(self.select):
                raise FeatureSpecError(f"{where}: select lists a component twice: {list(self.select)}")
            reads = RAW_WIDTH.get(self.transform, self.size)
            if len(self.select) != reads:
                raise FeatureSpecError(
                    f"{where}: select picks {len(self.select)} components but transform {self.transform} with "
                    f"size {self.size} reads {reads}"
                )
        if self.transform in OUT_WIDTH and self.size != OUT_WIDTH[self.transform]:
            raise FeatureSpecError(
                f"{where}: transform {self.transform} writes {OUT_WIDTH[self.transform]} values, size is {self.size}"
            )

    @property
    def by_name(self) -> bool:
        """True when `select` names components (the spec must be bound to a dataset's names)."""
        return bool(self.select) and isinstance(self.select[0], str)

    @property
    def raw_width(self) -> int | None:
        """Values per frame the feature must have exactly, or None when `select` only sets a lower bound."""
        if self.select:
            return None
        return RAW_WIDTH.get(self.transform, self.size)

    @property
    def min_raw_width(self) -> int:
        """Fewest values per frame the feature may have."""
        if self.select and not self.by_name:
            return max(int(s) for s in self.select) + 1
        return RAW_WIDTH.get(self.transform, self.size)

    def to_dict(self) -> dict:
        """JSON-ready form, as stored in an estimator file's header (fields at their defaults left out, so the
        builtin estimator's header reads as before)."""
        out: dict = {}
        if self.feature:
            out["feature"] = self.feature
            out["transform"] = self.transform
        out["size"] = self.size
        out["offset"] = list(self.offset)
        out["scale"] = list(self.scale)
        if self.select:
            out["select"] = list(self.select)
        if self.constant:
            out["constant"] = list(self.constant)
        if self.previous:
            out["previous"] = True
        if self.clip is not None:
            out["clip"] = self.clip
        if self.unnamed != "error":
            out["unnamed"] = self.unnamed
        return out

    @classmethod
    def from_dict(cls, data: Mapping) -> CriticInputEntry:
        """Inverse of to_dict; `size` may be left out where select, constant or the transform fix it."""
        select = tuple(s if isinstance(s, str) else int(s) for s in data.get("select", ()))
        constant = tuple(float(v) for v in data.get("constant", ()))
        transform = str(data.get("transform", "identity"))
        size = data.get("size")
        if size is None:
            size = OUT_WIDTH.get(transform) or len(constant) or len(select)
            if not size:
                raise FeatureSpecError(
                    f"critic input entry {data.get('feature', 'constant')!r}: give `size` (or `select`), the "
                    "number of values it reads"
                )
        clip = data.get("clip")
        return cls(
            feature=str(data.get("feature", "")),
            transform=transform,
            size=int(size),
            offset=tuple(float(v) for v in data.get("offset", ())),
            scale=tuple(float(v) for v in data.get("scale", ())),
            select=select,
            constant=constant,
            previous=bool(data.get("previous", False)),
            clip=None if clip is None else float(clip),
            unnamed=str(data.get("unnamed", "error")),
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
        return list(dict.fromkeys(e.feature for e in self.entries if e.feature))

    @property
    def needs_names(self) -> bool:
        """True when some entry selects components by name (see `bind`)."""
        return any(e.by_name for e in self.entries)

    def missing(self, available: Sequence[str]) -> list[str]:
        """Features the spec needs that `available` lacks."""
        have = set(available)
        return [f for f in self.features if f not in have]

    def bind(self, names: Mapping[str, object]) -> CriticInputSpec:
        """The spec with every by-name `select` replaced by the indices of those names in the dataset.

        `names` maps features to their component names as LeRobot's meta/info.json gives them (a list, a dict
        holding one list, or None). Raises FeatureSpecError naming the entry, the names it lacks and those the
        dataset has.
        """
        entries = []
        for pos, entry in enumerate(self.entries):
            if not entry.by_name:
                entries.append(entry)
                continue
            have = component_names(names.get(entry.feature))
            where = f"critic input block {pos} ({entry.feature})"
            if have is None or (entry.unnamed == "in_order" and not set(entry.select) & set(have)):
                if entry.unnamed == "in_order":
                    entries.append(replace(entry, select=tuple(range(len(entry.select)))))
                    continue
                raise FeatureSpecError(
                    f"{where} selects components by name ({', '.join(map(str, entry.select[:3]))}, ...) but the "
                    f"dataset gives {entry.feature!r} no names; select them by index, or set unnamed: in_order "
                    "if the feature is already in that order"
                )
            if len(set(have)) != len(have):
                raise FeatureSpecError(f"{where}: the dataset's names of {entry.feature!r} repeat a name: {have}")
            lacking = [n for n in entry.select if n not in have]
            if lacking:
                raise FeatureSpecError(
                    f"{where}: the dataset's {entry.feature!r} has no component named {', '.join(lacking)} "
                    f"(it has {', '.join(have)}); edit the spec's select to the dataset's names"
                )
            entries.append(replace(entry, select=tuple(have.index(n) for n in entry.select)))
        return CriticInputSpec(tuple(entries))

    def build(
        self,
        columns: Mapping[str, np.ndarray],
        episode: np.ndarray | None = None,
        names: Mapping[str, object] | None = None,
    ) -> np.ndarray:
        """Critic inputs, float32 (N, size), from feature columns of shape (N, ...) each.

        Args:
            columns: feature -> (N, ...) values, rows in time order.
            episode: (N,) episode index per row, for `previous` entries (None: one episode).
            names: feature -> component names, needed when an entry selects by name (see `bind`).

        Raises FeatureSpecError naming the missing features or the expected and found shapes.
        """
        if self.needs_names:
            if names is None:
                raise FeatureSpecError(
                    "the critic input spec selects components by name, but no feature names were given "
                    "(relabelling passes the dataset's meta/info.json names)"
                )
            return self.bind(names).build(columns, episode)
        missing = self.missing(list(columns))
        if missing:
            raise FeatureSpecError(
                f"the critic needs features the data lacks: {', '.join(missing)} "
                f"(present: {', '.join(sorted(columns)) or 'none'})"
            )
        n_rows = _row_count(self, columns)
        parts = []
        for entry in self.entries:
            if not entry.feature:
                parts.append(np.broadcast_to(np.asarray(entry.constant, np.float64), (n_rows, entry.size)))
                continue
            raw = np.asarray(columns[entry.feature], dtype=np.float64)
            raw = raw.reshape(raw.shape[0], -1) if raw.ndim != 1 else raw.reshape(-1, 1)
            if raw.shape[0] != n_rows:
                raise FeatureSpecError(
                    f"critic input entry {entry.feature!r} has {raw.shape[0]} rows, expected {n_rows}"
                )
            if entry.select:
                if raw.shape[1] < entry.min_raw_width:
                    raise FeatureSpecError(
                        f"critic input entry {entry.feature!r} selects component {entry.min_raw_width - 1} but the "
                        f"feature has {raw.shape[1]} values per frame"
                    )
                raw = raw[:, list(entry.select)]
            if entry.previous:
                raw = previous_frame(raw, episode)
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
            if entry.clip is not None:
                values = np.clip(values, -entry.clip, entry.clip)
            parts.append(values)
        return np.concatenate(parts, axis=1).astype(np.float32)

    def to_list(self) -> list[dict]:
        """JSON-ready form."""
        return [e.to_dict() for e in self.entries]

    @classmethod
    def from_list(cls, data: Sequence[Mapping]) -> CriticInputSpec:
        """Inverse of to_list."""
        return cls(tuple(CriticInputEntry.from_dict(d) for d in data))


def component_names(names: object) -> list[str] | None:
    """A feature's component names from LeRobot's `names` (a list, or a dict holding one list); None if absent."""
    if isinstance(names, Mapping):
        lists = [v for v in names.values() if isinstance(v, (list, tuple))]
        names = lists[0] if len(lists) == 1 else None
    if not isinstance(names, (list, tuple)) or not names:
        return None
    return [str(n) for n in names]


def previous_frame(values: np.ndarray, episode: np.ndarray | None) -> np.ndarray:
    """Each row's predecessor in the same episode, zeros on an episode's first row; (N, D) -> (N, D)."""
    out = np.zeros_like(values)
    if len(values) < 2:
        return out
    out[1:] = values[:-1]
    if episode is not None:
        episode = np.asarray(episode).reshape(-1)
        if len(episode) != len(values):
            raise FeatureSpecError(f"{len(episode)} episode indices for {len(values)} rows")
        out[1:][episode[1:] != episode[:-1]] = 0.0
    out[0] = 0.0
    return out


def _row_count(spec: CriticInputSpec, columns: Mapping[str, np.ndarray]) -> int:
    for entry in spec.entries:
        if entry.feature:
            return int(np.asarray(columns[entry.feature]).shape[0])
    raise FeatureSpecError("a critic input spec of constants only reads no frames; add a feature block")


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
    "OUT_WIDTH",
    "RAW_WIDTH",
    "TRANSFORMS",
    "UNNAMED",
    "CriticInputEntry",
    "CriticInputSpec",
    "component_names",
    "default_critic_spec",
    "previous_frame",
    "projected_gravity",
]
