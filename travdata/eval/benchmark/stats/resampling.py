"""Hierarchical bootstrap over learner seeds, then goals within each seed, paired across arms; the power line.

The benchmark's values come in (seeds, goals) tables per arm and scene (evaluation.GoalTable). A metric's
estimate is the mean over seeds of each seed's mean over goals (NaN entries, e.g. a success-only metric on
a failed episode, are left out of their seed's mean). One bootstrap replicate draws the seeds with
replacement, then for each drawn seed draws that scene's goals with replacement, and recomputes the estimate.
The draws are shared by every table passed together, so two arms are resampled pair-wise (the same seed slot
and goal for both) and a paired difference keeps its pairing. scipy.stats.bootstrap resamples a single level
only, hence these few numpy lines; the confidence interval is the percentile interval of the replicates.

With few seeds the bootstrap under-states the seed-to-seed spread (by about sqrt((S - 1) / S)); the
permutation test in `significance` does not rely on it.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.stats import norm


def hier_mean(values: np.ndarray) -> float:
    """Mean over seeds (rows) of each seed's mean over goals (columns), NaNs left out; NaN if nothing is defined."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # all-NaN rows: the seed has no defined value
        return float(np.nanmean(np.nanmean(np.asarray(values, float), axis=1)))


def seed_means(values: np.ndarray) -> np.ndarray:
    """(seeds,) each seed's mean over goals (NaN for a seed with no defined value)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return np.nanmean(np.asarray(values, float), axis=1)


def hierarchical_bootstrap(
    groups: Mapping[str, Sequence[np.ndarray]], n_boot: int, rng: np.random.Generator
) -> dict[str, list[np.ndarray]]:
    """Bootstrap replicates of `hier_mean` for every table, resampled jointly.

    `groups` maps a group (a scene) to tables of shape (seeds, goals of that group), one per arm; every
    table has the same seeds in the same order. Seeds are drawn once per replicate for all groups; goals
    are drawn per group and seed slot, the same for every table of the group. Returns, per group, one
    (n_boot,) array of replicates per table, in the order given.
    """
    shapes = {name: {np.shape(t) for t in tables} for name, tables in groups.items()}
    n_seeds = {shape[0] for s in shapes.values() for shape in s}
    if len(n_seeds) != 1 or any(len(s) != 1 for s in shapes.values()):
        raise ValueError(f"tables to resample together need the same seeds and, per group, the same goals: {shapes}")
    s = n_seeds.pop()
    seed_idx = rng.integers(0, s, size=(n_boot, s))
    out: dict[str, list[np.ndarray]] = {}
    for name, tables in groups.items():
        g = np.shape(tables[0])[1]
        goal_idx = rng.integers(0, g, size=(n_boot, s, g))
        reps = []
        for table in tables:
            drawn = np.asarray(table, float)[seed_idx[:, :, None], goal_idx]  # (n_boot, seeds, goals)
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)
                reps.append(np.nanmean(np.nanmean(drawn, axis=2), axis=1))
        out[name] = reps
    return out


@dataclass(frozen=True)
class Interval:
    """An estimate with its bootstrap CI and standard error (None where the data cannot give them)."""

    estimate: float | None
    low: float | None
    high: float | None
    se: float | None
    n_seeds: int
    n_goals: int

    @classmethod
    def from_replicates(
        cls, estimate: float, replicates: np.ndarray, level: float, n_seeds: int, n_goals: int
    ) -> Interval:
        """Percentile interval at `level` of the finite replicates; none for a single value (n = 1)."""
        reps = np.asarray(replicates, float)
        reps = reps[np.isfinite(reps)]
        if not np.isfinite(estimate):
            return cls(None, None, None, None, n_seeds, n_goals)
        if n_seeds * n_goals < 2 or reps.size < 2:
            return cls(float(estimate), None, None, None, n_seeds, n_goals)
        tail = 100 * (1 - level) / 2
        low, high = np.percentile(reps, [tail, 100 - tail])
        return cls(float(estimate), float(low), float(high), float(np.std(reps, ddof=1)), n_seeds, n_goals)

    def to_dict(self) -> dict[str, float | int | None]:
        return {
            "estimate": self.estimate,
            "ci_low": self.low,
            "ci_high": self.high,
            "se": self.se,
            "n_seeds": self.n_seeds,
            "n_goals": self.n_goals,
        }


def minimal_detectable_effect(se: float | None, alpha: float = 0.05, power: float = 0.8) -> float | None:
    """The smallest true difference a two-sided test at `alpha` detects with probability `power`.

    Normal approximation: MDE = (z_{1 - alpha/2} + z_{power}) * SE, with SE the bootstrap standard error of
    the paired difference (2.80 SE at alpha 0.05 and 80 % power). SE falls as 1/sqrt(n) in the independent
    units, so the MDE does too: more goals shrink the within-seed part, more seeds the between-seed part.
    """
    if se is None or not np.isfinite(se):
        return None
    return float((norm.ppf(1 - alpha / 2) + norm.ppf(power)) * se)


__all__ = ["Interval", "hier_mean", "hierarchical_bootstrap", "minimal_detectable_effect", "seed_means"]
