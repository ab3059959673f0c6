"""Selectable traversability estimators over dataset columns: the paper's, and its two baselines.

* ``value`` (the paper): T = w1 T_value + (1 - w1) T_track with MC-dropout V_terrain and V_flat;
* ``tracking``: T = T_track alone (the paper's "T from Tracking"); value, sigma and weight are written as 0;
* ``sysid``: T from a friction estimate identified from the proprioceptive history (the paper's "T from
  SysID"); `traversability.value` holds T_sysid, weight is 1, sigma 0.

Every estimator first checks the dataset's features against what it needs and reports every problem at once,
with expected and found shapes. Critic input specs that select joints by name are bound to the dataset's feature
names (`make_estimator(..., features=dataset.meta.features)`), so a critic trained with another joint order reads
the dataset's joints in its own order. A file whose `cost_window_s` is above zero gets its T averaged over that
many seconds of past frames (`WindowedCost`; the shipped files: one gait period of the simulated trot).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np

from travdata.errors import FeatureSpecError
from travdata.io.critic_obs import CriticInputSpec, component_names
from travdata.label.compose import TrackSpec, Traversability, compose
from travdata.label.cost_window import causal_window_mean, window_frames
from travdata.label.estimator_file import EstimatorFile


@dataclass(frozen=True)
class AtLeast:
    """A requirement of at least `n` values per frame (a critic input block that selects some components)."""

    n: int


Width = int | AtLeast
"""Values per frame a feature must have: exactly an int, or at least AtLeast.n."""


class Estimator(Protocol):
    """Anything that turns per-frame dataset columns into traversability outputs."""

    method: str

    def requirements(self) -> dict[str, Width]:
        """Features needed and the number of values per frame each must have (exactly, or AtLeast)."""
        ...

    def estimate(self, columns: Mapping[str, np.ndarray], episode: np.ndarray, fps: float) -> Traversability:
        """Outputs for N frames from columns (N, ...) with episode ids (N,) at `fps` frames per second."""
        ...


def check_features(requirements: Mapping[str, Width], available: Mapping[str, tuple[int, ...]], where: str) -> None:
    """Raise FeatureSpecError listing every missing feature and every shape mismatch at once.

    `available` maps feature names to their per-frame shapes (as in a LeRobot dataset's meta.features).
    """
    problems = []
    for name, width in requirements.items():
        if name not in available:
            problems.append(f"missing feature {name!r} (expected {width} values per frame)")
            continue
        found = int(np.prod(available[name])) if available[name] else 1
        if isinstance(width, AtLeast):
            if found < width.n:
                problems.append(
                    f"feature {name!r}: expected at least {width.n} values per frame, found shape "
                    f"{tuple(available[name])}"
                )
        elif found != width:
            problems.append(
                f"feature {name!r}: expected {width} values per frame, found shape {tuple(available[name])}"
            )
    if problems:
        raise FeatureSpecError(
            f"{where} does not fit the estimator:\n  - "
            + "\n  - ".join(problems)
            + "\n(convert the logs with the topics that provide them, or use an estimator whose critic input "
            "spec matches this dataset, or a baseline that needs only velocities: --estimator builtin:tracking)"
        )


def spec_requirements(spec: CriticInputSpec) -> dict[str, Width]:
    """Raw values per frame each feature of a critic input spec must have: exactly, or at least (a block that
    selects components). Where blocks disagree an exact width wins, so the check stays as strict as the data."""
    out: dict[str, Width] = {}
    for entry in spec.entries:
        if not entry.feature:
            continue
        width: Width = entry.raw_width if entry.raw_width is not None else AtLeast(entry.min_raw_width)
        out[entry.feature] = _merge_width(out.get(entry.feature), width)
    return out


def _merge_width(old: Width | None, new: Width) -> Width:
    if old is None:
        return new
    if isinstance(old, AtLeast) and isinstance(new, AtLeast):
        return AtLeast(max(old.n, new.n))
    return old if not isinstance(old, AtLeast) else new


def feature_names(features: Mapping[str, Mapping] | None) -> dict[str, list[str] | None] | None:
    """Component names per feature from LeRobot's meta.features (info.json's `features`), or None."""
    if features is None:
        return None
    return {name: component_names(info.get("names")) for name, info in features.items()}


def _track_requirements(track: TrackSpec) -> dict[str, int]:
    need = max(track.components) + 1
    return {track.command: max(need, 3), track.measured: max(need, 3)}


@dataclass(frozen=True)
class TrackingEstimator:
    """T = T_track."""

    track: TrackSpec
    method: str = "tracking"

    def requirements(self) -> dict[str, int]:
        """Command and measured velocity features."""
        return _track_requirements(self.track)

    def estimate(self, columns: Mapping[str, np.ndarray], episode: np.ndarray, fps: float) -> Traversability:
        """T_track for every frame; the value terms are zero."""
        t_track = self.track.compute(columns)
        zeros = np.zeros_like(t_track)
        return Traversability(cost=t_track, value=zeros, sigma=zeros, track=t_track, weight=zeros)


@dataclass(frozen=True)
class ValueEstimator:
    """The paper's estimator from an EstimatorFile with method 'value'."""

    file: EstimatorFile
    inference: str
    passes: int
    seed: int
    method: str = "value"
    names: Mapping[str, list[str] | None] | None = field(default=None, compare=False)
    """Component names of the dataset's features, for critic input blocks that select by name."""

    def requirements(self) -> dict[str, Width]:
        """Critic input features, the command and T_track's features."""
        req = spec_requirements(self.file.critic_input)
        req[self.file.command_feature] = _merge_width(req.get(self.file.command_feature), 3)
        for name, width in _track_requirements(self.file.track).items():
            req.setdefault(name, width)
        return req

    def estimate(self, columns: Mapping[str, np.ndarray], episode: np.ndarray, fps: float) -> Traversability:
        """MC-dropout V_terrain, V_flat and T_track composed into T."""
        # lazy: torch (~2 s) is for value estimators only; relabelling with SysID or tracking runs without it
        from travdata.label.mc_dropout import mc_dropout, plain_forward

        obs = self.file.critic_input.build(columns, episode, self.names)
        command = np.asarray(columns[self.file.command_feature], np.float32).reshape(len(obs), -1)
        terrain = mc_dropout(self.file.v_terrain, obs, self.inference, self.passes, self.seed)
        v_flat = plain_forward(self.file.v_flat, command)
        return compose(v_flat, terrain.mean, terrain.std, self.file.track.compute(columns), self.file.gains)


@dataclass(frozen=True)
class SysIdEstimator:
    """T from friction identified over a proprioceptive history."""

    file: EstimatorFile
    method: str = "sysid"
    names: Mapping[str, list[str] | None] | None = field(default=None, compare=False)
    """Component names of the dataset's features, for critic input blocks that select by name."""

    def requirements(self) -> dict[str, Width]:
        """Critic input features and the command / measured velocities."""
        req = spec_requirements(self.file.critic_input)
        for name, width in _track_requirements(self.file.track).items():
            req.setdefault(name, width)
        return req

    def estimate(self, columns: Mapping[str, np.ndarray], episode: np.ndarray, fps: float) -> Traversability:
        """Friction estimate -> T_sysid; the friction estimate is kept in `extra['friction']`."""
        signal = sysid_signal(self.file.critic_input, self.file.track, columns, episode, self.names)
        mu_hat = self.file.sysid.friction(signal, episode, fps)
        t_sysid = self.file.sysid.cost(mu_hat)
        t_track = self.file.track.compute(columns)
        zeros = np.zeros_like(t_sysid)
        return Traversability(
            cost=t_sysid,
            value=t_sysid,
            sigma=zeros,
            track=t_track,
            weight=np.ones_like(t_sysid),
            extra={"friction": mu_hat},
        )


def sysid_signal(
    spec: CriticInputSpec,
    track: TrackSpec,
    columns: Mapping[str, np.ndarray],
    episode: np.ndarray | None = None,
    names: Mapping[str, list[str] | None] | None = None,
) -> np.ndarray:
    """Per-frame SysID signal (N, D + 3): the critic input and the velocity error command - measured."""
    obs = spec.build(columns, episode, names).astype(np.float64)
    cmd = np.asarray(columns[track.command], np.float64).reshape(len(obs), -1)[:, :3]
    meas = np.asarray(columns[track.measured], np.float64).reshape(len(obs), -1)[:, :3]
    return np.hstack([obs, cmd - meas])


@dataclass(frozen=True)
class WindowedCost:
    """An estimator whose T is the causal mean of `inner`'s per-frame T over the last `window_s` seconds
    (`travdata.label.cost_window`); everything else `inner` returns stays per frame."""

    inner: Estimator
    window_s: float

    @property
    def method(self) -> str:
        """The inner estimator's method (value, tracking or sysid)."""
        return self.inner.method

    def requirements(self) -> dict[str, Width]:
        """The inner estimator's features."""
        return self.inner.requirements()

    def estimate(self, columns: Mapping[str, np.ndarray], episode: np.ndarray, fps: float) -> Traversability:
        """The inner estimate with `cost` replaced by its window mean (the per-frame T kept in `extra`)."""
        trav = self.inner.estimate(columns, episode, fps)
        frames = window_frames(self.window_s, fps)
        if frames == 1:
            return trav
        per_frame = np.asarray(trav.cost, np.float64)
        cost = causal_window_mean(per_frame, np.asarray(episode), frames)
        return replace(trav, cost=cost, extra={**trav.extra, "cost_per_frame": per_frame})


def make_estimator(
    file: EstimatorFile,
    inference: str | None = None,
    passes: int | None = None,
    seed: int | None = None,
    features: Mapping[str, Mapping] | None = None,
) -> Estimator:
    """The estimator an EstimatorFile describes; inference/passes/seed override the file's settings.

    `features` is the dataset's meta.features (info.json's `features`, with each feature's `names`): a critic
    input spec that selects components by name (joints in the critic's order) is bound to them; without it
    such a spec refuses to build.
    """
    names = feature_names(features)
    estimator: Estimator
    if file.method == "tracking":
        estimator = TrackingEstimator(file.track)
    elif file.method == "sysid":
        estimator = SysIdEstimator(file, names=names)
    else:
        estimator = ValueEstimator(
            file,
            inference or file.inference,
            passes if passes is not None else file.passes,
            seed if seed is not None else file.seed,
            names=names,
        )
    return WindowedCost(estimator, file.cost_window_s) if file.cost_window_s > 0 else estimator


__all__ = [
    "AtLeast",
    "Estimator",
    "SysIdEstimator",
    "TrackingEstimator",
    "ValueEstimator",
    "Width",
    "WindowedCost",
    "check_features",
    "feature_names",
    "make_estimator",
    "spec_requirements",
    "sysid_signal",
]
