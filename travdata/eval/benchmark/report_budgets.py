"""The report's sample-efficiency section: test-scene scores at 1/4, 1/2 and all of the training budget.

Reads results.json's `statistics.budget_curves` (stats.budgets) for the table and its runs' `budget_scenes`
for the plot, so it redraws from stored results without retraining.
"""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from travdata.eval.benchmark.evaluation import METRIC_BY_KEY
from travdata.eval.benchmark.report_format import fmt_interval, fmt_p
from travdata.eval.benchmark.stats.budgets import BUDGET_METRICS, budget_points, seed_score


def budget_lines(stats: dict[str, Any], study: str, image: str) -> list[str]:
    """Markdown: per metric, each arm's score at every budget fraction, its area and the reference's advantage."""
    rows = [r for r in stats.get("budget_curves", []) if r["study"] == study]
    if not rows:
        return []
    fractions = max((r["fractions"] for r in rows), key=len)
    head = " | ".join(f"at {f:g}" for f in fractions)
    lines = [
        "",
        "Sample efficiency on the test scenes: each arm scored on all test scenes (mean of the scene means) "
        "after these fractions of its training budget (online steps; gradient steps for BC), the area under "
        "that curve / its fraction range, and the first arm's paired advantage in area (positive: better) "
        "[95 % CI over seeds], with the seed-level test's unadjusted p:",
    ]
    for metric in BUDGET_METRICS:
        of_metric = [r for r in rows if r["metric"] == metric]
        if not of_metric:
            continue
        lines += [
            "",
            f"{METRIC_BY_KEY[metric].label}:",
            "",
            f"| arm | {head} | area | advantage of the first arm | p |",
            "|---|" + "---|" * (len(fractions) + 3),
        ]
        for r in of_metric:
            by_fraction = dict(zip(r["fractions"], r["at_fraction"], strict=True))
            cells = " | ".join(fmt_interval(by_fraction.get(f)) for f in fractions)
            adv = fmt_interval(r["advantage_of_reference"]) if "versus" in r else "-"
            lines.append(f"| {r['arm']} | {cells} | {fmt_interval(r['auc'])} | {adv} | {fmt_p(r.get('p_value'))} |")
    return [*lines, "", f"![budget curves]({image})", ""]


def plot_budgets(doc: dict[str, Any], study: str, out: Path) -> Path:
    """Each paper metric against the budget fraction per arm: every seed thin, the mean over seeds with a
    95 % bootstrap band over seeds (none for one seed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    per_arm: dict[str, list[dict[float, dict[str, Any]]]] = defaultdict(list)
    for run in doc["runs"]:
        for cell in run["cells"]:
            if cell["study"] == study:
                per_arm[cell["arm"]].append(dict(budget_points(run)))
    rng = np.random.default_rng(doc.get("statistics", {}).get("settings", {}).get("rng_seed", 0))
    fig, axes = plt.subplots(1, len(BUDGET_METRICS), figsize=(4.2 * len(BUDGET_METRICS), 3.6), dpi=100)
    for ax, metric in zip(np.atleast_1d(axes), BUDGET_METRICS, strict=True):
        for arm, runs in per_arm.items():
            x = sorted(set.intersection(*(set(points) for points in runs)))
            y = np.asarray([[seed_score(points[f], metric) for f in x] for points in runs])
            (line,) = ax.plot(x, np.nanmean(y, axis=0), marker="o", label=f"{arm} ({len(runs)})")
            for row in y:
                ax.plot(x, row, color=line.get_color(), lw=0.6, alpha=0.35)
            if len(runs) > 1:
                means = np.nanmean(y[rng.integers(0, len(y), size=(1000, len(y)))], axis=1)
                low, high = np.nanpercentile(means, [2.5, 97.5], axis=0)
                ax.fill_between(x, low, high, color=line.get_color(), alpha=0.15)
        ax.set_xlabel("fraction of the training budget")
        ax.set_ylabel(METRIC_BY_KEY[metric].label)
    if per_arm:
        np.atleast_1d(axes)[0].legend(fontsize=7, title="arm (seeds)", title_fontsize=7)
    fig.suptitle(f"{study}: test-scene scores along training (per seed; mean with 95 % CI over seeds)")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out


__all__ = ["budget_lines", "plot_budgets"]
