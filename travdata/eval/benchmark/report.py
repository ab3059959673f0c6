"""report.md and PNGs from a results document: per study the metrics with hierarchical-bootstrap CIs, the
paper's claims with their paired tests, Holm-adjusted p-values, power lines and verdicts, learning curves and
top-down trajectories per test scene (like Fig. 9). Every number comes from the document's `statistics`."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from travdata.eval.benchmark.envs import TEST_SCENES
from travdata.eval.benchmark.evaluation import METRIC_BY_KEY, METRIC_SPECS, METRICS, PAPER_METRICS, goal_tables
from travdata.eval.benchmark.report_budgets import budget_lines, plot_budgets
from travdata.eval.benchmark.report_format import fmt_interval
from travdata.eval.benchmark.report_format import fmt_p as _p
from travdata.eval.benchmark.stats.curves import curve_xy
from travdata.eval.benchmark.stats.resampling import seed_means
from travdata.eval.benchmark.studies import study_cells

ROBUST_METRICS = tuple(m for m in METRICS if m not in PAPER_METRICS)
TEST_TEXT = {
    "permutation": "an exact paired permutation test over learner seeds (sign flips of each seed's paired "
    "difference, scipy.stats.permutation_test; its p cannot go below 2 / 2^S with S seeds)",
    "t": "a one-sample t-test on each seed's paired difference (scipy.stats.ttest_1samp; assumes the per-seed "
    "differences, each a mean over the paired goals, near normal)",
}


def seed_values(doc: dict[str, Any]) -> dict[str, dict[str, dict[str, dict[str, list[float | None]]]]]:
    """study -> arm -> scene -> metric -> one value per seed (each the mean over that scene's goals, None where
    the metric is defined for none of them)."""
    out: dict = {}
    for study, arms in goal_tables(doc).items():
        for arm, scenes in arms.items():
            for scene, metrics in scenes.items():
                for m, table in metrics.items():
                    values = [float(v) if np.isfinite(v) else None for v in seed_means(table.values)]
                    out.setdefault(study, {}).setdefault(arm, {}).setdefault(scene, {})[m] = values
    return out


def _num(x: float | None, digits: int = 2) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def _index(rows: list[dict[str, Any]], *keys: str) -> dict[tuple, dict[str, Any]]:
    return {tuple(r[k] for k in keys): r for r in rows}


def _metric_lines() -> list[str]:
    lines = ["", "## Metrics", ""]
    for m in METRIC_SPECS:
        better = "higher" if m.higher_is_better else "lower"
        tag = " **(paper)**" if m.paper else ""
        lines.append(f"- `{m.key}`{tag}, {better} is better: {m.description}.")
    lines += [
        "",
        "The paper's figures (Figs. 11-14) correspond to `speed_m_s`, `trav_cost_s` and `collisions`: averages "
        "over every episode, timed-out ones included. The other metrics are robust forms beside them.",
    ]
    return lines


def _method_lines(doc: dict[str, Any]) -> list[str]:
    st = doc["statistics"]["settings"]
    return [
        "",
        "## Statistics",
        "",
        f"Paired design: every arm and seed faces the same start, goals and evaluation seeds per scene. Estimates "
        f"are the mean over learner seeds of each seed's mean over goals; intervals are {st['ci_level']:.0%} "
        f"percentile intervals of a hierarchical bootstrap ({st['n_boot']} replicates, seeds resampled, then "
        f"goals within each seed, arms resampled pair-wise; RNG seed {st['rng_seed']}). Each claim is tested by "
        f"{TEST_TEXT[st.get('test', 'permutation')]}, with Holm's correction over the claims of its study "
        "(statsmodels). The test takes the goals as given (each seed's difference is a mean over the same "
        "goals), while the intervals resample goals too, so they also cover a new draw of goals: a p below α can "
        "sit beside an interval that covers 0 where the goals, not the seeds, carry the spread. "
        f"Power line: MDE = (z_(1-α/2) + z_power) × bootstrap SE of the paired difference (α {st['alpha']}, "
        f"power {st['power']:.0%}), against a paper-sized effect (the paper's stated %, or "
        f"{st['default_effect_pct']:g} % where it states a direction only, of the reference arm's mean). "
        "IQM and probability of improvement (P(improve): a seed of the claim's better arm beats one of the "
        "worse arm) are over per-seed values (rliable).",
        "",
        "Verdict rule: 'underpowered' with fewer than 2 seeds, or when even the most extreme outcome could not "
        "reach Holm-adjusted p < α with this many seeds (permutation test: 2 / 2^S × claims); 'reproduced' "
        "when Holm-adjusted p < α in the paper's direction; 'not reproduced' when significant the other way, "
        "or not significant although MDE <= the paper-sized effect; otherwise 'underpowered'. Magnitude: "
        "whether the effect's CI reaches the paper's stated %.",
        "",
        _shared_stage_line(doc),
    ]


def _shared_stage_line(doc: dict[str, Any]) -> str:
    seed = doc.get("stage_seed", 0)
    if doc.get("reseed_stages"):
        return (
            "Stages per seed (reseed_stages): learner seed s uses the depth planner (Stage 2) and the recorded, "
            f"relabelled, embedded offline data (Stage 3) of stage seed {seed} + s, so the intervals cover the "
            "variation of the depth planner and its demonstrations, and of the human stand-in's noise, too."
        )
    return (
        "Shared stages: the depth planner (Stage 2), the recorded logs and the relabelled, embedded offline data "
        f"(Stage 3) are built once from stage seed {seed} and shared by every learner seed (they are the costly, "
        "content-addressed part, so each study and seed reuses them); the intervals therefore cover learner-seed "
        "and goal variation, not the demonstrations' (BenchmarkConfig.reseed_stages gives each seed its own)."
    )


def _study_lines(doc: dict[str, Any], study: str) -> list[str]:
    stats = doc["statistics"]
    summ = _index([r for r in stats["summaries"] if r["study"] == study], "arm", "scene", "metric")
    arms = list(dict.fromkeys(k[0] for k in summ))
    seeds = max((r["n_seeds"] for r in summ.values()), default=0)
    goals = max((r["n_goals"] for r in summ.values()), default=0)
    lines = ["", f"## Study: {study}", "", f"{seeds} learner seed(s) × {goals} goal(s) per scene.", ""]

    def table(metrics: tuple[str, ...], with_paper: bool) -> list[str]:
        head = "| arm | scene | " + " | ".join(METRIC_BY_KEY[m].label for m in metrics)
        out = [head + (" | paper |" if with_paper else " |"), "|---|---|" + "---|" * (len(metrics) + with_paper)]
        for arm in arms:
            for scene in TEST_SCENES:
                if (arm, scene, metrics[0]) not in summ:
                    continue
                cells = [fmt_interval(summ[(arm, scene, m)]) for m in metrics]
                paper = [
                    f"{METRIC_BY_KEY[m].label} {summ[(arm, scene, m)]['paper'][0]:.2f} ± "
                    f"{summ[(arm, scene, m)]['paper'][1]:.2f}"
                    for m in metrics
                    if summ[(arm, scene, m)].get("paper")
                ]
                row = f"| {arm} | {scene} | " + " | ".join(cells)
                out.append(row + (f" | {'; '.join(paper)} |" if with_paper else " |"))
        return out

    lines += ["The paper's metrics (estimate [95 % CI]):", "", *table(PAPER_METRICS, True), ""]
    lines += ["Robust forms:", "", *table(ROBUST_METRICS, False), ""]
    lines += [
        "IQM over seeds (paper's metrics):",
        "",
        "| arm | scene | " + " | ".join(METRIC_BY_KEY[m].label for m in PAPER_METRICS) + " |",
        "|---|---|" + "---|" * len(PAPER_METRICS),
    ]
    for arm in arms:
        for scene in TEST_SCENES:
            if (arm, scene, PAPER_METRICS[0]) in summ:
                cells = [_num(summ[(arm, scene, m)]["iqm"]) for m in PAPER_METRICS]
                lines.append(f"| {arm} | {scene} | " + " | ".join(cells) + " |")
    lines += _comparison_lines(stats, study)
    claims = [c for c in stats["claims"] if c["study"] == study]
    if claims:
        lines += [
            "",
            "The paper's claims (advantage: the difference in the paper's direction, positive = as claimed):",
            "",
            "| claim | paper | effect % [CI] | advantage [CI] | p | p (Holm) | power: MDE vs paper-sized "
            "(seeds × goals) | P(improve) | verdict | magnitude |",
            "|---|---|---|---|---|---|---|---|---|---|",
        ]
        for c in claims:
            if c["verdict"] == "not run":
                lines.append(f"| {c['claim']} | {_paper_effect(c)} | - | - | - | - | - | - | not run | - |")
                continue
            pw = c["power"]
            power = f"{_num(pw['mde'], 3)} vs {_num(pw['paper_sized_effect'], 3)} ({pw['n_seeds']} × {pw['n_goals']})"
            lines.append(
                f"| {c['claim']} | {_paper_effect(c)} | {fmt_interval(c['effect_pct'], 0)} | "
                f"{fmt_interval(c['advantage'])} | {_p(c['p_value'])} | {_p(c['p_holm'])} | {power} | "
                f"{_num(c['probability_of_improvement'])} | **{c['verdict']}** | {c['magnitude']} |"
            )
        lines += ["", "Why each verdict:", ""]
        lines += [f"- {c['claim']}: {c['reason']}. Source: {c['source']}." for c in claims]
        robust = [(c, m, r) for c in claims for m, r in c.get("robust", {}).items()]
        if robust:
            lines += [
                "",
                "The same claims on the robust metrics (unadjusted p, for reading beside the paper's metric):",
                "",
                "| claim | metric | effect % [CI] | advantage [CI] | p | P(improve) |",
                "|---|---|---|---|---|---|",
            ]
            for c, m, r in robust:
                lines.append(
                    f"| {c['claim']} | {m} | {fmt_interval(r['effect_pct'], 0)} | {fmt_interval(r['advantage'])} | "
                    f"{_p(r['p_value'])} | {_num(r['probability_of_improvement'])} |"
                )
    lines += _curve_lines(stats, study)
    lines += ["", f"![learning curves]({study}_curves.png)", ""]
    lines += budget_lines(stats, study, f"{study}_budgets.png")
    lines += [f"![{s}]({study}_{s}_trajectories.png)" for s in TEST_SCENES]
    return lines


CONTROL_NOTES = {
    "rlpd_no_offline": "RLPD's learner with no offline samples (RLPD over it: the effect of the offline data)",
    "sac_rlpd_critic": "vanilla SAC with RLPD's critic, LayerNorm, dropout and ensemble (SAC under it: the "
    "effect of the network; RLPD over it: offline data plus RLPD's entropy target)",
}


def _comparison_lines(stats: dict[str, Any], study: str) -> list[str]:
    """The reference arm's paired advantage over every other arm on the paper's metrics, with p."""
    rows = _index([r for r in stats["comparisons"] if r["study"] == study], "versus", "scene", "metric")
    if not rows:
        return []
    ref = next(iter(rows.values()))["arm"]
    lines = [
        "",
        f"Paired advantage of `{ref}` over each arm (positive: `{ref}` better; [95 % CI], unadjusted p):",
        "",
        "| versus | scene | " + " | ".join(METRIC_BY_KEY[m].label for m in PAPER_METRICS) + " |",
        "|---|---|" + "---|" * len(PAPER_METRICS),
    ]
    for versus, scene in dict.fromkeys((k[0], k[1]) for k in rows):
        cells = [
            f"{fmt_interval(rows[(versus, scene, m)]['advantage'])}, p {_p(rows[(versus, scene, m)]['p_value'])}"
            for m in PAPER_METRICS
        ]
        lines.append(f"| {versus} | {scene} | " + " | ".join(cells) + " |")
    controls = [a for a in dict.fromkeys(k[0] for k in rows) if a in CONTROL_NOTES]
    if controls:
        lines += ["", "Controls (extra arms, not the paper's):", ""]
        lines += [f"- `{a}`: {CONTROL_NOTES[a]}." for a in controls]
    return lines


def _curve_lines(stats: dict[str, Any], study: str) -> list[str]:
    """Area under the learning curve (mean evaluation return along training) per arm."""
    rows = [r for r in stats.get("learning_curves", []) if r["study"] == study]
    if not rows:
        return []
    lines = [
        "",
        "Sample efficiency: area under the learning curve / its x range (mean evaluation return in the training "
        "scene along training; BC's x is gradient steps) [95 % CI over seeds]:",
        "",
        "| arm | AUC | advantage of the first arm [CI] | p |",
        "|---|---|---|---|",
    ]
    for r in rows:
        adv = fmt_interval(r["advantage_of_reference"]) if "versus" in r else "-"
        lines.append(f"| {r['arm']} | {fmt_interval(r['auc'])} | {adv} | {_p(r.get('p_value'))} |")
    if len({cell.estimator for cell in study_cells(study)}) > 1:
        lines += ["", "Each arm's return counts r_terrain = -T of its own estimator, whose T has its own scale (see "
                  "the relabelled datasets' mean T above), so these areas do not compare the arms; the test-scene "
                  "scores below do."]
    return lines


def _paper_effect(c: dict[str, Any]) -> str:
    if c["paper_effect_pct"] is None:
        return "direction only"
    return f"{'≥ ' if c['paper_at_least'] else ''}{c['paper_effect_pct']:.0f} %"


def markdown(doc: dict[str, Any]) -> str:
    """The report text."""
    p = doc["profile"]
    versions = ", ".join(f"{k} {v}" for k, v in doc.get("versions", {}).items())
    lines = [
        "# travdata benchmark report",
        "",
        f"Profile `{p['name']}`, {doc['seeds']} seed(s), study `{doc['study']}`, executor `{doc['executor']}`; "
        f"travdata {doc['travdata_version']} (commit {doc.get('git_commit') or 'unknown'}); "
        f"wall time {doc['wall_s'] / 60:.1f} min on {doc['machine']['platform']} "
        f"({doc['machine']['cpus']} CPUs, load {doc['machine'].get('load_avg')}).",
        "",
        f"Versions: {versions}.",
        "",
        f"Budgets: depth planner {p['depth_steps']} steps; offline data {p['human_logs']} human + "
        f"{p['depth_logs']} depth-planner logs of {p['log_s']:.0f} s; online {p['online_steps']} planner steps "
        f"per method, UTD {p['utd']}, batch {p['batch']}; BC {p['bc_steps']} gradient steps; "
        f"{p['eval_goals']} goals per test scene, {p['goal_timeout_s']:.0f} s each.",
    ]
    lines += _metric_lines()
    lines += _method_lines(doc)
    notes = doc["statistics"].get("notes", [])
    if notes:
        lines += ["", "Notes:", "", *[f"- {n}" for n in notes]]
    lines += _stage_lines(doc)
    studies = list(dict.fromkeys(r["study"] for r in doc["statistics"]["summaries"]))
    for study in studies:
        lines += _study_lines(doc, study)
    return "\n".join(lines) + "\n"


def _stage_lines(doc: dict[str, Any]) -> list[str]:
    """What Stages 2 and 3 produced: the depth planner's curve and the recorded demonstrations."""
    stages = doc["stages"]
    curve = ", ".join(f"{pt['eval/return']:.1f}" for pt in stages["depth_planner"]["curve"])
    lines = [
        "",
        "## Stages 2 and 3",
        "",
        f"Depth-only planner (SAC, r_goal + r_FoV + r_collision), evaluation return along training: {curve}.",
        "",
        "| log | demonstrator | seconds | goals reached | pool time (s) | collisions |",
        "|---|---|---|---|---|---|",
    ]
    for log in stages["logs"]:
        lines.append(
            f"| {log['name']} | {log['demonstrator']} | {log['seconds']:.0f} | {log['goals_reached']} | "
            f"{log['pool_time_s']:.1f} | {log['collisions']} |"
        )
    for cell, summary in stages.get("relabelled", {}).items():
        lines.append("")
        lines.append(
            f"Relabelled `{cell}` (source/estimator): {summary['frames']} frames, mean T "
            f"{summary['mean_cost']:.3f}, mean w1 {summary['mean_weight']:.2f}."
        )
    return lines


def plot_curves(doc: dict[str, Any], study: str, out: Path) -> Path:
    """Evaluation return along training per arm: each seed's curve (thin) and the mean over seeds with its
    95 % bootstrap band over seeds (percentiles of resampled seed means at every point; none for one seed)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    per_arm: dict[str, list[tuple[np.ndarray, np.ndarray]]] = defaultdict(list)
    bc_arms = set()
    for run in doc["runs"]:
        for cell in run["cells"]:
            if cell["study"] != study or not run["curve"]:
                continue
            if run["spec"]["method"] == "bc":
                bc_arms.add(cell["arm"])
            per_arm[cell["arm"]].append(curve_xy(run))
    rng = np.random.default_rng(doc.get("statistics", {}).get("settings", {}).get("rng_seed", 0))
    fig, ax = plt.subplots(figsize=(6, 4), dpi=100)
    for arm, curves in per_arm.items():
        n = min(len(x) for x, _ in curves)
        x = np.asarray(curves[0][0][:n])
        y = np.asarray([c[1][:n] for c in curves])
        note = "; x = gradient steps" if arm in bc_arms else ""
        label = f"{arm} ({len(curves)} seed{'s' if len(curves) > 1 else ''}{note})"
        (line,) = ax.plot(x, y.mean(axis=0), marker="o", label=label)
        for row in y:
            ax.plot(x, row, color=line.get_color(), lw=0.6, alpha=0.35)
        if len(curves) > 1:
            means = y[rng.integers(0, len(y), size=(1000, len(y)))].mean(axis=1)
            low, high = np.percentile(means, [2.5, 97.5], axis=0)
            ax.fill_between(x, low, high, color=line.get_color(), alpha=0.15)
    ax.set_xlabel("online planner steps")
    ax.set_ylabel("evaluation return (training scene)")
    ax.set_title(f"{study}: learning curves (per seed; mean with 95 % CI over seeds)")
    if per_arm:
        ax.legend(fontsize=8)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out


def plot_trajectories(doc: dict[str, Any], study: str, scene: str, out: Path) -> Path:
    """The scene's map (pools, obstacles, goals) with every arm's seed-0 trajectories."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import patches

    from travdata.sim.scene import generate_scene
    from travdata.sim.scene_spec import GOAL_RADIUS_M, GRASS_RGBA, OBSTACLE_RGBA, POOL_RGBA

    spec = generate_scene(scene)
    half = spec.arena_half_m
    fig, ax = plt.subplots(figsize=(6, 6), dpi=100)
    ax.add_patch(patches.Rectangle((-half, -half), 2 * half, 2 * half, color=GRASS_RGBA[:3], zorder=0))
    for pool in spec.pools:
        ax.add_patch(_shape(ax, pool.shape, pool.x, pool.y, pool.yaw, pool.size, POOL_RGBA[:3], 1))
    for obs in spec.obstacles:
        shape, size = obs.footprint
        ax.add_patch(_shape(ax, shape, obs.x, obs.y, obs.yaw, size, OBSTACLE_RGBA[obs.kind][:3], 3))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    arms: dict[str, int] = {}
    goals = set()
    for run in doc["runs"]:
        if run["spec"]["seed"] != 0 or scene not in run["scenes"]:
            continue
        for cell in run["cells"]:
            if cell["study"] != study:
                continue
            c = colours[arms.setdefault(cell["arm"], len(arms)) % len(colours)]
            for k, ep in enumerate(run["scenes"][scene]["episodes"]):
                t = np.asarray(ep["trajectory"], float).reshape(-1, 2)
                ax.plot(t[:, 0], t[:, 1], color=c, lw=1.2, zorder=5, label=cell["arm"] if k == 0 else None)
                goals.add(tuple(ep["goal"]))
    for gx, gy in goals:
        ax.add_patch(patches.Circle((gx, gy), GOAL_RADIUS_M, fill=False, ls="--", ec="blue", zorder=4))
    ax.set_xlim(-half, half)
    ax.set_ylim(-half, half)
    ax.set_aspect("equal")
    ax.set_title(f"{study}: {scene} obstacles (seed 0)")
    if arms:
        ax.legend(fontsize=8, loc="upper right")
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out


def _shape(ax: Any, kind: str, x: float, y: float, yaw: float, size: tuple[float, ...], colour: Any, z: int) -> Any:
    from matplotlib import patches, transforms

    if kind == "disk":
        return patches.Circle((x, y), size[0], color=colour, zorder=z)
    rect = patches.Rectangle((x - size[0], y - size[1]), 2 * size[0], 2 * size[1], color=colour, zorder=z)
    rect.set_transform(transforms.Affine2D().rotate_around(x, y, yaw) + ax.transData)
    return rect


def write_report(doc: dict[str, Any], out: Path) -> list[Path]:
    """Write report.md and the PNGs into `out`; returns the files written."""
    out = Path(out)
    written = []
    for study in dict.fromkeys(r["study"] for r in doc["statistics"]["summaries"]):
        written.append(plot_curves(doc, study, out / f"{study}_curves.png"))
        written.append(plot_budgets(doc, study, out / f"{study}_budgets.png"))
        for scene in TEST_SCENES:
            written.append(plot_trajectories(doc, study, scene, out / f"{study}_{scene}_trajectories.png"))
    (out / "report.md").write_text(markdown(doc))
    return [out / "report.md", *written]


__all__ = ["fmt_interval", "markdown", "plot_curves", "plot_trajectories", "seed_values", "write_report"]
