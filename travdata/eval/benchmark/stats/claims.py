"""The statistics section of results.json: every metric's CI, every paired difference, every paper claim's test.

`summarise(doc)` reads the per-goal, per-seed episode records of a results document (evaluation.goal_tables)
and returns JSON-ready lists:

- summaries: per study, arm, scene and metric, the estimate with its hierarchical-bootstrap 95 % CI
  (resampling seeds, then goals within seed), the IQM over seeds and the per-seed values;
- comparisons: per study, every arm against the study's reference arm (the paper's choice) in every scene
  and metric: the paired advantage with its CI, the effect in %, the permutation p-value and the
  probability of improvement over seeds;
- claims: every claim of paper.PAPER_CLAIMS whose study ran: the same on the claim's metric, Holm-adjusted
  within the study, the power line and a verdict (`verdict`), with the metric's robust forms beside it;
- learning_curves: per study and arm the area under the learning curve over seeds (`curves`);
- budget_curves: per study, arm and paper metric the test-scene score at 1/4, 1/2 and all of the training
  budget and the area under it (`budgets`).

Paired means: the two arms' tables are aligned seed by seed and goal by goal, and a goal enters the
difference only where the metric is defined for both (for the success-only metrics: goals both arms reached).
Every random draw comes from a generator seeded by StatsSettings.rng_seed and the item's name, so the
numbers are reproducible and do not depend on which other studies ran.
"""

from __future__ import annotations

import zlib
from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from travdata.errors import ConfigError
from travdata.eval.benchmark.evaluation import METRIC_BY_KEY, METRICS, ROBUST_FORMS, GoalTable, goal_tables
from travdata.eval.benchmark.paper import PAPER_CLAIMS, PAPER_FIGURES, Claim
from travdata.eval.benchmark.stats.budgets import budget_curve_stats
from travdata.eval.benchmark.stats.curves import learning_curve_stats
from travdata.eval.benchmark.stats.resampling import (
    Interval,
    hier_mean,
    hierarchical_bootstrap,
    minimal_detectable_effect,
    seed_means,
)
from travdata.eval.benchmark.stats.significance import (
    holm,
    iqm,
    paired_permutation_p,
    paired_t_p,
    probability_of_improvement,
    seeds_needed,
    smallest_attainable_p,
)
from travdata.eval.benchmark.studies import study_cells

VERDICTS = ("reproduced", "not reproduced", "underpowered", "not run")
TESTS = ("permutation", "t")


@dataclass(frozen=True)
class StatsSettings:
    """How the statistics are computed (stored in results.json beside them)."""

    n_boot: int = 2000
    """Bootstrap replicates per estimate."""
    ci_level: float = 0.95
    rng_seed: int = 20_240_521
    """Root seed of every bootstrap and permutation draw."""
    alpha: float = 0.05
    """Family-wise error rate of each study's claims (Holm) and the MDE's test level."""
    power: float = 0.80
    """Power of the minimal detectable effect."""
    default_effect_pct: float = 12.0
    """Effect size a claim without a stated % is judged against: the smallest the paper states (Fig. 14)."""
    test: str = "permutation"
    """Seed-level paired test: 'permutation' (exact sign flips, scipy.stats.permutation_test; its p cannot go
    below 2 / 2^S) or 't' (one-sample t-test on the per-seed differences, which assumes them near normal)."""

    def __post_init__(self) -> None:
        if self.test not in TESTS:
            raise ConfigError(f"StatsSettings.test must be one of {TESTS}, not {self.test!r}")


def _rng(settings: StatsSettings, name: str) -> np.random.Generator:
    return np.random.default_rng([settings.rng_seed, zlib.crc32(name.encode())])


def _aligned(ta: GoalTable, tb: GoalTable, paired: bool) -> tuple[np.ndarray, np.ndarray, tuple[int, ...]]:
    """Both tables on their common seeds and goals; with `paired`, NaN wherever either is NaN."""
    seeds = tuple(s for s in ta.seeds if s in tb.seeds)
    a = ta.values[[ta.seeds.index(s) for s in seeds]]
    b = tb.values[[tb.seeds.index(s) for s in seeds]]
    g = min(a.shape[1], b.shape[1])
    a, b = a[:, :g].copy(), b[:, :g].copy()
    if paired:
        gap = np.isnan(a) | np.isnan(b)
        a[gap] = np.nan
        b[gap] = np.nan
    return a, b, seeds


@dataclass(frozen=True)
class Contrast:
    """A paired comparison: the advantage of arm a over arm b (positive: a better) and its test."""

    advantage: Interval
    effect_pct: Interval
    """100 * advantage / the reference arm's mean."""
    reference_mean: float | None
    p_value: float | None
    per_seed: list[float | None]
    """Each seed's paired advantage (its mean over paired goals)."""
    poi: float | None
    """Probability that a seed of a beats a seed of b (over per-seed means, in `scene`)."""
    mde: float | None

    def to_dict(self) -> dict[str, Any]:
        return {
            "advantage": self.advantage.to_dict(),
            "effect_pct": self.effect_pct.to_dict(),
            "reference_mean": self.reference_mean,
            "p_value": self.p_value,
            "per_seed_advantage": self.per_seed,
            "probability_of_improvement": self.poi,
            "mde": self.mde,
        }


def contrast(
    a: Mapping[str, GoalTable],
    b: Mapping[str, GoalTable],
    weights: Mapping[str, float],
    *,
    higher_is_better: bool,
    reference: str,
    settings: StatsSettings,
    name: str,
) -> Contrast:
    """Advantage of a over b, sum over scenes of weight * (oriented mean difference), tested over seeds.

    `a`, `b`: scene -> table of one metric; `weights` scene -> coefficient ({scene: 1} for a plain
    comparison, {unseen: 1, sparse: -0.5, dense: -0.5} for a drop in the unseen scene). The effect in % is
    relative to the mean of arm `reference` ('a' or 'b') in the first scene of `weights`.
    """
    sign = 1.0 if higher_is_better else -1.0
    main = next(iter(weights))
    pairs = {scene: _aligned(a[scene], b[scene], paired=True) for scene in weights}
    seeds = sorted(set.intersection(*(set(p[2]) for p in pairs.values())))
    tables = {}
    for scene, (ta, tb, s) in pairs.items():
        rows = [s.index(x) for x in seeds]
        tables[scene] = (ta[rows], tb[rows])
    n_goals = tables[main][0].shape[1] if seeds else 0
    if not seeds or n_goals == 0:
        empty = Interval(None, None, None, None, 0, 0)
        return Contrast(empty, empty, None, None, [], None, None)
    reps = hierarchical_bootstrap({sc: list(t) for sc, t in tables.items()}, settings.n_boot, _rng(settings, name))
    point = sum(w * sign * (hier_mean(tables[sc][0]) - hier_mean(tables[sc][1])) for sc, w in weights.items())
    boot = sum(w * sign * (reps[sc][0] - reps[sc][1]) for sc, w in weights.items())
    per_seed = sum(w * sign * (seed_means(tables[sc][0]) - seed_means(tables[sc][1])) for sc, w in weights.items())
    k = 0 if reference == "a" else 1
    ref = hier_mean(tables[main][k])
    adv = Interval.from_replicates(point, boot, settings.ci_level, len(seeds), n_goals)
    if np.isfinite(ref) and abs(ref) > 1e-9:
        with np.errstate(divide="ignore", invalid="ignore"):
            pct_reps = 100 * boot / reps[main][k]
        eff = Interval.from_replicates(100 * point / ref, pct_reps, settings.ci_level, len(seeds), n_goals)
    else:
        eff = Interval(None, None, None, None, len(seeds), n_goals)
    perm_rng = _rng(settings, name + "/perm")
    p = paired_t_p(per_seed) if settings.test == "t" else paired_permutation_p(per_seed, perm_rng)
    poi = probability_of_improvement(seed_means(tables[main][0]), seed_means(tables[main][1]), higher_is_better)
    return Contrast(
        adv,
        eff,
        float(ref) if np.isfinite(ref) else None,
        p,
        [float(v) if np.isfinite(v) else None for v in np.atleast_1d(per_seed)],
        poi,
        minimal_detectable_effect(adv.se, settings.alpha, settings.power),
    )


def verdict(
    *,
    n_seeds: int,
    advantage: float | None,
    p_holm: float | None,
    mde: float | None,
    paper_sized: float | None,
    holm_floor: float,
    alpha: float,
    seeds_for_holm: int,
) -> tuple[str, str]:
    """(verdict, reason) of one claim. The rule, in order:

    1. fewer than two learner seeds per arm -> 'underpowered' (seed-to-seed variance unknown, no test);
    2. the smallest Holm-adjusted p this many seeds can give (`holm_floor`: claims in the study x the
       permutation test's smallest p) is >= alpha -> 'underpowered' (no outcome could be significant);
    3. Holm-adjusted p < alpha -> 'reproduced' if the advantage is positive (the paper's direction),
       'not reproduced' if negative (significant the other way);
    4. not significant: 'not reproduced' if the run could detect a paper-sized effect (MDE at alpha and
       80 % power <= `paper_sized`, the paper's stated %, or StatsSettings.default_effect_pct without one,
       of the reference arm's measured mean), else 'underpowered'.
    """
    if advantage is None:
        return "underpowered", "no goal where the metric is defined for both arms"
    if n_seeds < 2:
        return "underpowered", "fewer than 2 learner seeds per arm: seed-to-seed variance unknown, no test"
    if holm_floor >= alpha:
        return "underpowered", (
            f"{n_seeds} seeds: the permutation test's smallest Holm-adjusted p is {holm_floor:.3g} >= {alpha:g}; "
            f"needs >= {seeds_for_holm} seeds"
        )
    if p_holm is not None and p_holm < alpha:
        if advantage > 0:
            return "reproduced", f"Holm-adjusted p {p_holm:.3g} < {alpha:g}, in the paper's direction"
        return "not reproduced", f"Holm-adjusted p {p_holm:.3g} < {alpha:g}, against the paper's direction"
    if mde is not None and paper_sized is not None and mde <= paper_sized:
        return "not reproduced", f"not significant although a paper-sized effect ({paper_sized:.3g}) >= MDE {mde:.3g}"
    if paper_sized is None:
        return "underpowered", "not significant; no paper-sized effect to compare (reference mean 0 or undefined)"
    return (
        "underpowered",
        f"not significant and MDE {mde if mde is None else f'{mde:.3g}'} > paper-sized {paper_sized:.3g}",
    )


def magnitude(claim: Claim, effect: Interval) -> str:
    """How the measured effect % compares with the paper's: consistent | smaller | larger | n/a."""
    if claim.paper_pct is None or effect.low is None or effect.high is None:
        return "n/a"
    if effect.high < claim.paper_pct:
        return "smaller"
    if not claim.at_least and effect.low > claim.paper_pct:
        return "larger"
    return "consistent"


def _claim_weights(claim: Claim) -> dict[str, float]:
    weights = {claim.scene: 1.0}
    for scene in claim.versus_scenes:
        weights[scene] = -1.0 / len(claim.versus_scenes)
    return weights


def _claim_rows(study: str, arms: Mapping[str, Any], settings: StatsSettings) -> list[dict[str, Any]]:
    claims = [c for c in PAPER_CLAIMS if c.study == study]
    rows: list[dict[str, Any]] = []
    tested: list[Contrast | None] = []
    for claim in claims:
        spec = METRIC_BY_KEY[claim.metric]
        row: dict[str, Any] = {
            "id": claim.id,
            "study": study,
            "claim": claim.describe(spec.higher_is_better),
            "scene": claim.scene,
            "metric": claim.metric,
            "better": claim.better,
            "worse": claim.worse,
            "versus_scenes": list(claim.versus_scenes),
            "paper_effect_pct": claim.paper_pct,
            "paper_at_least": claim.at_least,
            "effect_relative_to": claim.relative_to,
            "source": claim.source,
        }
        scenes = _claim_weights(claim)
        if not all(arm in arms and all(s in arms[arm] for s in scenes) for arm in (claim.better, claim.worse)):
            rows.append({**row, "verdict": "not run", "reason": "an arm or scene of the claim was not run"})
            tested.append(None)
            continue
        ref = "b" if claim.relative_to == "worse" else "a"

        def one(metric: str, claim: Claim = claim, scenes: dict[str, float] = scenes, ref: str = ref) -> Contrast:
            return contrast(
                {s: arms[claim.better][s][metric] for s in scenes},
                {s: arms[claim.worse][s][metric] for s in scenes},
                scenes,
                higher_is_better=METRIC_BY_KEY[metric].higher_is_better,
                reference=ref,
                settings=settings,
                name=f"claim/{claim.id}/{metric}",
            )

        result = one(claim.metric)
        row.update(result.to_dict())
        row["robust"] = {m: one(m).to_dict() for m in ROBUST_FORMS.get(claim.metric, ())}
        rows.append(row)
        tested.append(result)
    adjusted = holm([t.p_value if t is not None else None for t in tested])
    m = sum(p is not None for p in adjusted)
    for row, result, p_adj, claim in zip(rows, tested, adjusted, claims, strict=True):
        if result is None:
            continue
        n_seeds = result.advantage.n_seeds
        pct = claim.paper_pct if claim.paper_pct is not None else settings.default_effect_pct
        ref = result.reference_mean
        sized = None if ref is None or abs(ref) < 1e-9 else abs(ref) * pct / 100
        floor = max(m, 1) * smallest_attainable_p(n_seeds, test=settings.test)
        v, reason = verdict(
            n_seeds=n_seeds,
            advantage=result.advantage.estimate,
            p_holm=p_adj,
            mde=result.mde,
            paper_sized=sized,
            holm_floor=floor,
            alpha=settings.alpha,
            seeds_for_holm=2 if settings.test == "t" else seeds_needed(max(m, 1), settings.alpha),
        )
        row.update(
            {
                "p_holm": p_adj,
                "claims_in_family": m,
                "paper_sized_effect": sized,
                "power": {
                    "mde": result.mde,
                    "alpha": settings.alpha,
                    "power": settings.power,
                    "n_seeds": n_seeds,
                    "n_goals": result.advantage.n_goals,
                    "smallest_holm_p": min(floor, 1.0),
                    "paper_sized_effect": sized,
                    "detectable": bool(result.mde is not None and sized is not None and result.mde <= sized),
                },
                "verdict": v,
                "reason": reason,
                "magnitude": magnitude(claim, result.effect_pct),
            }
        )
    return rows


def _summaries(study: str, arms: Mapping[str, Any], settings: StatsSettings) -> list[dict[str, Any]]:
    rows = []
    for arm, scenes in arms.items():
        for scene, metrics in scenes.items():
            for metric in METRICS:
                table: GoalTable = metrics[metric]
                name = f"summary/{study}/{arm}/{scene}/{metric}"
                reps = hierarchical_bootstrap({scene: [table.values]}, settings.n_boot, _rng(settings, name))
                iv = Interval.from_replicates(
                    hier_mean(table.values), reps[scene][0], settings.ci_level, *table.values.shape
                )
                per_seed = seed_means(table.values)
                rows.append(
                    {
                        "study": study,
                        "arm": arm,
                        "scene": scene,
                        "metric": metric,
                        **iv.to_dict(),
                        "iqm": iqm(per_seed),
                        "seeds": list(table.seeds),
                        "per_seed": [float(v) if np.isfinite(v) else None for v in per_seed],
                        "paper": PAPER_FIGURES.get((study, arm, scene, metric)),
                    }
                )
    return rows


def _comparisons(study: str, arms: Mapping[str, Any], settings: StatsSettings) -> list[dict[str, Any]]:
    known = [c.arm for c in study_cells(study, controls=True)]
    order = [a for a in known if a in arms] + [a for a in arms if a not in known]
    if not order:
        return []
    ref, rows = order[0], []
    for arm in order[1:]:
        for scene in arms[ref]:
            if scene not in arms[arm]:
                continue
            for metric in METRICS:
                c = contrast(
                    {scene: arms[ref][scene][metric]},
                    {scene: arms[arm][scene][metric]},
                    {scene: 1.0},
                    higher_is_better=METRIC_BY_KEY[metric].higher_is_better,
                    reference="b",
                    settings=settings,
                    name=f"comparison/{study}/{ref}>{arm}/{scene}/{metric}",
                )
                rows.append(
                    {"study": study, "arm": ref, "versus": arm, "scene": scene, "metric": metric, **c.to_dict()}
                )
    return rows


def summarise(doc: dict[str, Any], settings: StatsSettings = StatsSettings()) -> dict[str, Any]:
    """The results document's 'statistics' section (see the module docstring)."""
    tables = goal_tables(doc)
    out: dict[str, Any] = {"settings": asdict(settings), "summaries": [], "comparisons": [], "claims": []}
    for study, arms in tables.items():
        out["summaries"] += _summaries(study, arms, settings)
        out["comparisons"] += _comparisons(study, arms, settings)
        out["claims"] += _claim_rows(study, arms, settings)
    out["learning_curves"] = learning_curve_stats(doc, settings)
    out["budget_curves"] = budget_curve_stats(doc, settings)
    return out


__all__ = ["VERDICTS", "Contrast", "StatsSettings", "contrast", "magnitude", "summarise", "verdict"]
