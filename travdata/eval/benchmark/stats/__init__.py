"""Statistics of a benchmark run: hierarchical bootstrap CIs, paired tests with Holm's correction, power, claims."""

from travdata.eval.benchmark.stats.claims import StatsSettings, summarise
from travdata.eval.benchmark.stats.resampling import Interval, hierarchical_bootstrap, minimal_detectable_effect
from travdata.eval.benchmark.stats.significance import (
    holm,
    iqm,
    paired_permutation_p,
    probability_of_improvement,
    smallest_attainable_p,
)

__all__ = [
    "Interval",
    "StatsSettings",
    "hierarchical_bootstrap",
    "holm",
    "iqm",
    "minimal_detectable_effect",
    "paired_permutation_p",
    "probability_of_improvement",
    "smallest_attainable_p",
    "summarise",
]
