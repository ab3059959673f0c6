"""Sample efficiency from the learning curves: the area under each run's curve, its CI over seeds, paired tests.

Every run stores its evaluation return in the training scene at `curve_points` budgets (result.json's
`curve`). The area under that curve, divided by the x range it covers, is the mean return over training:
a learner that gets good sooner scores higher at the same final return. x is environment steps for the
online learners and gradient steps for BC (which takes no environment step), so BC's area is comparable
as "mean return along training", not step for step. A run with one curve point has its return as area.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence
from typing import Any

import numpy as np

from travdata.eval.benchmark.stats.resampling import Interval
from travdata.eval.benchmark.stats.significance import seed_test_p
from travdata.eval.benchmark.studies import study_cells

RETURN_KEY = "eval/return"


def curve_xy(run: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """(x, evaluation return) of a run's learning curve: env steps, or gradient steps for BC."""
    x_key = "charts/updates" if run["spec"]["method"] == "bc" else "charts/env_steps"
    curve = run.get("curve") or []
    x = np.asarray([pt.get(x_key, i) for i, pt in enumerate(curve)], float)
    y = np.asarray([pt[RETURN_KEY] for pt in curve], float)
    return x, y


def curve_auc(x: Sequence[float], y: Sequence[float]) -> float | None:
    """Trapezoid area under (x, y) over the x range (the mean of y along x); y[0] for one point."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    if y.size == 0:
        return None
    if y.size == 1 or x[-1] <= x[0]:
        return float(np.mean(y))
    return float(np.trapezoid(y, x) / (x[-1] - x[0]))


def seed_interval(values: np.ndarray, n_boot: int, level: float, rng: np.random.Generator) -> Interval:
    """The mean over seeds of `values` (NaNs dropped) with its bootstrap CI over seeds."""
    values = values[np.isfinite(values)]
    if values.size == 0:
        return Interval(None, None, None, None, 0, 0)
    reps = values[rng.integers(0, values.size, size=(n_boot, values.size))].mean(axis=1)
    return Interval.from_replicates(float(values.mean()), reps, level, values.size, 1)


def learning_curve_stats(doc: dict[str, Any], settings: Any) -> list[dict[str, Any]]:
    """Per study and arm: the per-seed areas, their mean with a bootstrap CI over seeds, and the paired
    advantage of the study's first arm (the paper's choice) with the p-value of the seed-level test."""
    per: dict[str, dict[str, dict[int, float]]] = {}
    for run in doc["runs"]:
        auc = curve_auc(*curve_xy(run))
        if auc is None:
            continue
        for cell in run["cells"]:
            per.setdefault(cell["study"], {}).setdefault(cell["arm"], {})[int(run["spec"]["seed"])] = auc
    rows = []
    for study, arms in per.items():
        known = [c.arm for c in study_cells(study, controls=True)]
        order = [a for a in known if a in arms] + [a for a in arms if a not in known]
        ref = order[0]
        for arm in order:
            by_seed = arms[arm]
            rng = np.random.default_rng([settings.rng_seed, zlib.crc32(f"auc/{study}/{arm}".encode())])
            seeds = sorted(by_seed)
            values = np.asarray([by_seed[s] for s in seeds])
            row = {
                "study": study,
                "arm": arm,
                "seeds": seeds,
                "per_seed_auc": values.tolist(),
                "auc": seed_interval(values, settings.n_boot, settings.ci_level, rng).to_dict(),
            }
            if arm != ref:
                common = [s for s in seeds if s in arms[ref]]
                diff = np.asarray([arms[ref][s] - by_seed[s] for s in common])
                row["versus"] = ref
                row["advantage_of_reference"] = seed_interval(diff, settings.n_boot, settings.ci_level, rng).to_dict()
                row["p_value"] = seed_test_p(diff, rng, settings.test)
            rows.append(row)
    return rows


__all__ = ["RETURN_KEY", "curve_auc", "curve_xy", "learning_curve_stats", "seed_interval"]
