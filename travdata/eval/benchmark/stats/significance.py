"""Paired tests over learner seeds (scipy's permutation test), Holm's correction (statsmodels), IQM and
probability of improvement over seeds (rliable).

The unit of every test is the learner seed: under "the two arms train equally good planners", swapping the
arms' labels at a seed leaves the data as likely, so the test flips the sign of each seed's paired
difference (its mean over the paired goals). Goals are not exchangeable units of their own: the goals of
one seed share that seed's two learners, so flipping them one by one would test "these two trained
planners differ", not "the method is better". With S seeds the exact test has 2^S sign patterns, so its
smallest two-sided p-value is 2 / 2^S (0.0625 at 5 seeds) whatever the data: see `smallest_attainable_p`.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from rliable import metrics as rly
from scipy.stats import permutation_test, ttest_1samp
from statsmodels.stats.multitest import multipletests

N_PERMUTATIONS = 9999
"""Random sign patterns when 2^S exceeds this; otherwise scipy enumerates all of them (exact test)."""


def _mean(x: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(x, axis=axis)


def paired_permutation_p(
    per_seed_diff: Sequence[float], rng: np.random.Generator, n_resamples: int = N_PERMUTATIONS
) -> float | None:
    """Two-sided p-value of "mean paired difference = 0" by sign flips of the per-seed differences.

    `per_seed_diff`: one paired difference per learner seed (NaNs dropped). None with fewer than two seeds.
    """
    d = np.asarray(per_seed_diff, float)
    d = d[np.isfinite(d)]
    if d.size < 2:
        return None
    if np.allclose(d, 0.0):
        return 1.0
    res = permutation_test(
        (d,),
        _mean,
        permutation_type="samples",
        vectorized=True,
        n_resamples=n_resamples,
        alternative="two-sided",
        rng=rng,
    )
    return float(min(1.0, res.pvalue))


def paired_t_p(per_seed_diff: Sequence[float]) -> float | None:
    """Two-sided p-value of a one-sample t-test on the per-seed paired differences (None below two seeds).

    The alternative to the permutation test (StatsSettings.test = "t"): each per-seed difference is a mean
    over the paired goals, so close to normal, and the t-test's p-value is not bounded below by 2 / 2^S.
    """
    d = np.asarray(per_seed_diff, float)
    d = d[np.isfinite(d)]
    if d.size < 2:
        return None
    if np.allclose(d, d[0]):
        return 1.0 if np.isclose(d[0], 0.0) else 0.0
    return float(ttest_1samp(d, 0.0).pvalue)


def seed_test_p(per_seed_diff: Sequence[float], rng: np.random.Generator, test: str = "permutation") -> float | None:
    """The two-sided p-value of the chosen seed-level test ('permutation' or 't') on per-seed differences."""
    return paired_t_p(per_seed_diff) if test == "t" else paired_permutation_p(per_seed_diff, rng)


def smallest_attainable_p(n_seeds: int, n_resamples: int = N_PERMUTATIONS, test: str = "permutation") -> float:
    """The smallest two-sided p-value the seed-level test can return with `n_seeds` seeds (1.0 below two)."""
    if n_seeds < 2:
        return 1.0
    if test == "t":
        return 0.0
    if 2**n_seeds <= n_resamples:
        return 2.0 / 2**n_seeds
    return 2.0 / (n_resamples + 1)


def seeds_needed(n_claims: int, alpha: float = 0.05, n_resamples: int = N_PERMUTATIONS) -> int:
    """Fewest seeds at which Holm's correction over `n_claims` tests can reach p < alpha at all."""
    s = 2
    while n_claims * smallest_attainable_p(s, n_resamples) >= alpha and s < 64:
        s += 1
    return s


def holm(pvalues: Sequence[float | None]) -> list[float | None]:
    """Holm-adjusted p-values (family-wise error control), None kept in place for claims without a test."""
    idx = [i for i, p in enumerate(pvalues) if p is not None]
    out: list[float | None] = [None] * len(pvalues)
    if idx:
        adjusted = multipletests([pvalues[i] for i in idx], method="holm")[1]
        for i, p in zip(idx, adjusted, strict=True):
            out[i] = float(p)
    return out


def iqm(per_seed: Sequence[float]) -> float | None:
    """Interquartile mean over seeds (rliable's aggregate_iqm: the mean of the middle 50 %)."""
    x = np.asarray(per_seed, float)
    x = x[np.isfinite(x)]
    if x.size == 0:
        return None
    return float(rly.aggregate_iqm(x[:, None]))


def probability_of_improvement(
    x_seeds: Sequence[float], y_seeds: Sequence[float], higher_is_better: bool
) -> float | None:
    """P(a seed of X beats a seed of Y) + P(tie) / 2, over the per-seed values (rliable, Mann-Whitney U)."""
    x = np.asarray(x_seeds, float)
    y = np.asarray(y_seeds, float)
    x, y = x[np.isfinite(x)], y[np.isfinite(y)]
    if x.size == 0 or y.size == 0:
        return None
    sign = 1.0 if higher_is_better else -1.0
    return float(rly.probability_of_improvement(sign * x[:, None], sign * y[:, None]))


__all__ = [
    "N_PERMUTATIONS",
    "holm",
    "iqm",
    "paired_permutation_p",
    "paired_t_p",
    "probability_of_improvement",
    "seed_test_p",
    "seeds_needed",
    "smallest_attainable_p",
]
