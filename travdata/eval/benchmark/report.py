"""report.md and PNGs from a results document: tables (mean +- std over seeds), the paper's figures and
orderings beside ours, learning curves per study and top-down trajectories per test scene (like Fig. 9)."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from travdata.eval.benchmark.envs import TEST_SCENES
from travdata.eval.benchmark.evaluation import METRICS
from travdata.eval.benchmark.paper import PAPER_FIGURES, PAPER_ORDERINGS, Ordering

LABELS = {"speed_m_s": "speed (m/s)", "trav_cost_s": "trav. cost (s)", "collisions": "collisions", "success": "success"}


def seed_values(doc: dict[str, Any]) -> dict[str, dict[str, dict[str, dict[str, list[float]]]]]:
    """study -> arm -> scene -> metric -> one value per seed (each the mean over that scene's goals)."""
    out: dict = defaultdict(lambda: defaultdict(lambda: defaultdict(lambda: defaultdict(list))))
    for run in doc["runs"]:
        for cell in run["cells"]:
            for scene, res in run["scenes"].items():
                for m in METRICS:
                    out[cell["study"]][cell["arm"]][scene][m].append(float(res[m]))
    return out


def _fmt(values: list[float]) -> str:
    if not values:
        return "-"
    std = float(np.std(values, ddof=1)) if len(values) > 1 else 0.0
    return f"{np.mean(values):.2f} ± {std:.2f}"


def check_ordering(o: Ordering, values: dict) -> tuple[str, str, str]:
    """(verdict, detail, significance) for one ordering against the seed means.

    verdict is 'yes' | 'no' | 'tie' | 'n/a'; significance is 'n<2' with fewer than two seeds per arm,
    otherwise whether the gap exceeds twice its standard error (sqrt(s_a^2/n_a + s_b^2/n_b)).
    """
    arms = values.get(o.study, {})
    a = arms.get(o.better, {}).get(o.scene, {}).get(o.metric, [])
    b = arms.get(o.worse, {}).get(o.scene, {}).get(o.metric, [])
    if not a or not b:
        return "n/a", "arm not run", "-"
    ma, mb = float(np.mean(a)), float(np.mean(b))
    detail = f"{ma:.2f} vs {mb:.2f}"
    if len(a) < 2 or len(b) < 2:
        significance = "n<2"
    else:
        se = float(np.sqrt(np.var(a, ddof=1) / len(a) + np.var(b, ddof=1) / len(b)))
        significance = "yes" if abs(ma - mb) > 2.0 * se else "no"
    if np.isclose(ma, mb, atol=1e-9):
        return "tie", detail, significance
    return ("yes" if (ma > mb) == o.higher else "no"), detail, significance


def markdown(doc: dict[str, Any]) -> str:
    """The report text."""
    values = seed_values(doc)
    p = doc["profile"]
    lines = [
        "# travdata benchmark report",
        "",
        f"Profile `{p['name']}`, {doc['seeds']} seed(s), study `{doc['study']}`, executor `{doc['executor']}`; "
        f"travdata {doc['travdata_version']} (commit {doc.get('git_commit') or 'unknown'}); "
        f"wall time {doc['wall_s'] / 60:.1f} min on {doc['machine']['platform']} "
        f"({doc['machine']['cpus']} CPUs, load {doc['machine'].get('load_avg')}).",
        "",
        f"Budgets: depth planner {p['depth_steps']} steps; offline data {p['human_logs']} human + "
        f"{p['depth_logs']} depth-planner logs of {p['log_s']:.0f} s; online {p['online_steps']} planner steps "
        f"per method, UTD {p['utd']}, batch {p['batch']}; BC {p['bc_steps']} gradient steps; "
        f"{p['eval_goals']} goals per test scene, {p['goal_timeout_s']:.0f} s each.",
        "",
        "Metrics per test scene, mean ± std over seeds of the per-seed mean over goals: average speed (path "
        "length / time), traversability cost (seconds on pool ground, ground truth), collisions (contact "
        "episodes with obstacles), success (goal reached in time). Paper figures are given where the paper "
        "states them in its text (its bar charts are not readable as numbers).",
    ]
    lines += _stage_lines(doc)
    for study in values:
        lines += [
            "",
            f"## Study: {study}",
            "",
            "| arm | scene | " + " | ".join(LABELS[m] for m in METRICS) + " | paper |",
            "|---|---|" + "---|" * (len(METRICS) + 1),
        ]
        for arm, scenes in values[study].items():
            for scene in TEST_SCENES:
                if scene not in scenes:
                    continue
                paper = [
                    f"{LABELS[m]} {PAPER_FIGURES[(study, arm, scene, m)][0]:.2f} ± "
                    f"{PAPER_FIGURES[(study, arm, scene, m)][1]:.2f}"
                    for m in METRICS
                    if (study, arm, scene, m) in PAPER_FIGURES
                ]
                lines.append(
                    f"| {arm} | {scene} | "
                    + " | ".join(_fmt(scenes[scene][m]) for m in METRICS)
                    + f" | {'; '.join(paper) or ''} |"
                )
        orderings = [o for o in PAPER_ORDERINGS if o.study == study]
        if orderings:
            lines += [
                "",
                "Paper's orderings (significant: the gap exceeds 2 standard errors over seeds):",
                "",
                "| claim | reproduced | ours | significant | paper's source |",
                "|---|---|---|---|---|",
            ]
            for o in orderings:
                verdict, detail, significance = check_ordering(o, values)
                lines.append(f"| {o.describe()} | {verdict} | {detail} | {significance} | {o.source} |")
        lines += ["", f"![learning curves]({study}_curves.png)", ""]
        lines += [f"![{s}]({study}_{s}_trajectories.png)" for s in TEST_SCENES]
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
    if doc["seeds"] < 3 or doc["profile"]["name"] != "paper":
        lines += [
            "",
            f"Note: profile `{doc['profile']['name']}` with {doc['seeds']} seed(s) is far below the "
            "paper's budgets; a '± 0.00' means one seed, and orderings at this scale are indicative only.",
        ]
    return lines


def plot_curves(doc: dict[str, Any], study: str, out: Path) -> Path:
    """Evaluation return along training per arm: mean over seeds with a +-1 std band."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    per_arm: dict[str, list[tuple[list[float], list[float]]]] = defaultdict(list)
    bc_arms = set()
    for run in doc["runs"]:
        for cell in run["cells"]:
            if cell["study"] != study or not run["curve"]:
                continue
            bc = run["spec"]["method"] == "bc"
            if bc:
                bc_arms.add(cell["arm"])
            x = [pt["charts/updates" if bc else "charts/env_steps"] for pt in run["curve"]]
            per_arm[cell["arm"]].append((x, [pt["eval/return"] for pt in run["curve"]]))
    fig, ax = plt.subplots(figsize=(6, 4), dpi=100)
    for arm, curves in per_arm.items():
        n = min(len(x) for x, _ in curves)
        x = np.asarray(curves[0][0][:n])
        y = np.asarray([c[1][:n] for c in curves])
        mean, std = y.mean(axis=0), y.std(axis=0)
        note = "; x = gradient steps" if arm in bc_arms else ""
        label = f"{arm} ({len(curves)} seed{'s' if len(curves) > 1 else ''}{note})"
        (line,) = ax.plot(x, mean, marker="o", label=label)
        if len(curves) > 1:
            ax.fill_between(x, mean - std, mean + std, color=line.get_color(), alpha=0.15)
    ax.set_xlabel("online planner steps")
    ax.set_ylabel("evaluation return (training scene)")
    ax.set_title(f"{study}: learning curves (mean ± std over seeds)")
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

    from travdata.sim.scene import GOAL_RADIUS_M, GRASS_RGBA, OBSTACLE_RGBA, POOL_RGBA, generate_scene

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
    for study in seed_values(doc):
        written.append(plot_curves(doc, study, out / f"{study}_curves.png"))
        for scene in TEST_SCENES:
            written.append(plot_trajectories(doc, study, scene, out / f"{study}_{scene}_trajectories.png"))
    (out / "report.md").write_text(markdown(doc))
    return [out / "report.md", *written]


__all__ = ["check_ordering", "markdown", "plot_curves", "plot_trajectories", "seed_values", "write_report"]
