"""Sample efficiency on the test scenes: every arm scored at fractions of its training budget (1/4, 1/2, all).

Each Stage-4 run is scored on the test scenes at `profile.budget_fractions` of its training (result.json's
`budget_scenes`) and at the end (`scenes`). For each paper metric this module gives, per study and arm, the
mean over seeds at each fraction with its bootstrap CI over seeds, each seed's area under the metric-vs-fraction
curve (divided by the fraction range: the mean score along training, so an arm that is good sooner scores
higher at the same final value), the areas' CI, and the study reference arm's paired advantage with the
seed-level test of StatsSettings.test. A seed's score at a fraction is the mean of its per-scene means over the
test scenes where the metric is defined. Runs stored before budget scoring contribute their final point only.
"""

from __future__ import annotations

import zlib
from typing import Any

import numpy as np

from travdata.eval.benchmark.evaluation import METRIC_BY_KEY
from travdata.eval.benchmark.stats.curves import curve_auc, seed_interval
from travdata.eval.benchmark.stats.significance import seed_test_p
from travdata.eval.benchmark.studies import study_cells

BUDGET_KEY = "budget_scenes"
"""result.json: the test-scene scores at profile.budget_fractions of the training budget, before the end's
(`scenes`): a list of {fraction, steps, scenes} in budget order (written by runs.run_job)."""
BUDGET_METRICS = ("success", "trav_cost_s", "speed_m_s")
"""The metrics whose budget curves are reported: success rate and two of the paper's three."""


def budget_points(run: dict[str, Any]) -> list[tuple[float, dict[str, Any]]]:
    """(fraction of the training budget, scenes) of a run's test-scene scores, the final one (1.0) last."""
    points = [(float(b["fraction"]), b["scenes"]) for b in run.get(BUDGET_KEY) or []]
    return [*points, (1.0, run["scenes"])]


def seed_score(scenes: dict[str, Any], metric: str) -> float:
    """The mean over test scenes of a run's per-scene means of `metric` (NaN where no scene defines it)."""
    values = [float(res[metric]) for res in scenes.values() if res.get(metric) is not None]
    return float(np.mean(values)) if values else float("nan")


def budget_curve_stats(doc: dict[str, Any], settings: Any) -> list[dict[str, Any]]:
    """Rows (study, arm, metric): per-fraction means with CIs, per-seed areas, the reference arm's advantage."""
    per: dict[str, dict[str, dict[int, dict[float, dict[str, Any]]]]] = {}
    for run in doc["runs"]:
        points = dict(budget_points(run))
        for cell in run["cells"]:
            per.setdefault(cell["study"], {}).setdefault(cell["arm"], {})[int(run["spec"]["seed"])] = points
    rows = []
    for study, arms in per.items():
        known = [c.arm for c in study_cells(study, controls=True)]
        order = [a for a in known if a in arms] + [a for a in arms if a not in known]
        ref = order[0]
        for metric in BUDGET_METRICS:
            sign = 1.0 if METRIC_BY_KEY[metric].higher_is_better else -1.0
            areas: dict[str, dict[int, float]] = {}
            for arm in order:
                by_seed = arms[arm]
                seeds = sorted(by_seed)
                fractions = sorted(set.intersection(*(set(by_seed[s]) for s in seeds)))
                table = np.asarray([[seed_score(by_seed[s][f], metric) for f in fractions] for s in seeds])
                rng = np.random.default_rng([settings.rng_seed, zlib.crc32(f"budget/{study}/{arm}/{metric}".encode())])
                auc = [_auc(fractions, row) for row in table]
                areas[arm] = dict(zip(seeds, auc, strict=True))
                row: dict[str, Any] = {
                    "study": study,
                    "arm": arm,
                    "metric": metric,
                    "fractions": fractions,
                    "seeds": seeds,
                    "per_seed": [[_finite(v) for v in r] for r in table],
                    "at_fraction": [
                        seed_interval(table[:, j], settings.n_boot, settings.ci_level, rng).to_dict()
                        for j in range(len(fractions))
                    ],
                    "per_seed_auc": [_finite(a) for a in auc],
                    "auc": seed_interval(np.asarray(auc), settings.n_boot, settings.ci_level, rng).to_dict(),
                }
                if arm != ref:
                    common = [s for s in seeds if s in areas[ref]]
                    diff = np.asarray([sign * (areas[ref][s] - areas[arm][s]) for s in common])
                    row["versus"] = ref
                    row["advantage_of_reference"] = seed_interval(
                        diff, settings.n_boot, settings.ci_level, rng
                    ).to_dict()
                    row["p_value"] = seed_test_p(diff, rng, settings.test)
                rows.append(row)
    return rows


def _auc(fractions: list[float], values: np.ndarray) -> float:
    keep = np.isfinite(values)
    area = curve_auc(np.asarray(fractions)[keep], values[keep])
    return float("nan") if area is None else area


def _finite(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


__all__ = ["BUDGET_KEY", "BUDGET_METRICS", "budget_curve_stats", "budget_points", "seed_score"]
