"""Assemble bench/benchmark_paper.md from the paper-profile reruns and print the README's claim summary.

`bash bench/paper_reruns.sh OUT` saves each finished study's report (report.md, and results.json less the runs'
episodes) into the record set of the environment it ran in (bench/paper_runs/<set>/studies/<study>/, see
bench/paper_records.py). This script writes one markdown file: a header that says what produced the numbers (the
records' code commit, each study's set with its CPU and package versions, seeds, the runs' own training-and-scoring
time from their records, since a study's `wall_s` covers only its last, resumed call), then each study's report as
the benchmark wrote it (figures are not kept in the repository; their links are replaced by a note). With
`--summary` it prints a markdown table of every claim's verdict for the README instead.

Usage: python bench/paper_report.py [--out bench/benchmark_paper.md] [--summary]
"""

from __future__ import annotations

import argparse
import gzip
import json
import re
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RECORDS = ROOT / "bench" / "paper_runs"
STUDIES = ("methods", "estimator", "inputs", "data")
IMAGE = re.compile(r"^!\[[^\]]*\]\([^)]*\.png\)\s*$")


@dataclass(frozen=True)
class SavedStudy:
    """One study's saved report, with the record set (environment) its runs come from."""

    name: str
    set_folder: Path
    manifest: dict
    results: dict
    report: str


def saved_studies() -> dict[str, SavedStudy]:
    """Study name -> its saved report; where sets hold the same study, the one with the most runs."""
    found: dict[str, SavedStudy] = {}
    for manifest_path in sorted(RECORDS.glob("*/manifest.json")):
        folder = manifest_path.parent
        for study in STUDIES:
            results, report = folder / "studies" / study / "results.json.gz", folder / "studies" / study / "report.md"
            if not (results.exists() and report.exists()):
                continue
            saved = SavedStudy(study, folder, json.loads(manifest_path.read_text()),
                               json.loads(gzip.decompress(results.read_bytes())), report.read_text())
            if study not in found or len(saved.results["runs"]) > len(found[study].results["runs"]):
                found[study] = saved
    return {s: found[s] for s in STUDIES if s in found}


def run_seconds(set_folder: Path) -> dict[str, float]:
    """Run id -> the seconds its record in this set says it took (training, budget-fraction scoring, checkpoints)."""
    seconds = {}
    for record in sorted((set_folder / "records").glob("*.json.gz")):
        doc = json.loads(gzip.decompress(record.read_bytes()))
        seconds[doc["run_id"]] = float(doc["seconds"])
    return seconds


LAST_CALL_ONLY = frozenset({"rlpd-rgbd-mixed-sysid-s3-3049646f8d", "rlpd-rgbd-mixed-sysid-s4-bf790a0515"})
"""Runs resumed from a checkpoint before records summed a run's calls (f20bd15): their seconds cover
only the last call (these two resumed in session 9 from chunks 11 and 10 of 12), so they are not a run's time."""


def _minutes_by_method(results: dict, seconds: dict[str, float]) -> str:
    """'rlpd 24-61 min (5 runs), ...' for the runs of one study (the records' seconds, else results.json's)."""
    by_method: dict[str, list[float]] = {}
    partial: dict[str, int] = {}
    for run in results["runs"]:
        method = run["spec"]["method"]
        if run["run_id"] in LAST_CALL_ONLY:
            partial[method] = partial.get(method, 0) + 1
            continue
        s = seconds.get(run["run_id"], float(run.get("seconds", 0.0)))
        by_method.setdefault(method, []).append(s / 60.0)
    return ", ".join(
        f"{m} {min(v):.0f}-{max(v):.0f} min ({len(v)} runs"
        + (f"; {partial[m]} resumed runs left out: their records time only the last call" if m in partial else "")
        + ")"
        for m, v in by_method.items()
    )


def _environment_line(study: SavedStudy) -> str:
    env = study.manifest.get("environment", {})
    machine = study.results.get("machine") or {}
    size = "" if not machine else f", {machine['cpus']} CPUs, {machine['memory_bytes'] / 2**30:.0f} GiB"
    versions = ", ".join(f"{k} {v}" for k, v in env.get("versions", {}).items())
    return f"- `{study.set_folder.name}`: {env.get('cpu', 'unknown')}{size}, no GPU; {versions}."


def header(studies: dict[str, SavedStudy]) -> str:
    commits = sorted({s.manifest["code_commit"][:10] for s in studies.values()})
    lines = [
        "# Measured: `travdata benchmark methods`, paper profile (issue 14's reruns)",
        "",
        "Numbers from real training and evaluation; nothing below each study's heading is hand-written: each is the",
        "`report.md` that `bash bench/paper_reruns.sh OUT` left in OUT/<study>/ (`travdata benchmark methods --study",
        "STUDY --seeds N --profile paper --test t --workers 2 --out OUT`) and `bench/paper_records.py save` kept in",
        "the study's record set, assembled by `python bench/paper_report.py`. The figures those reports link are",
        "written into OUT and not kept in the repository.",
        "",
        f"- travdata's code: commit {', '.join(commits)} (the runs' records, stage checksums and each set's `pip",
        "  freeze` are in `bench/paper_runs/<set>/`). The commit each report names is the rerun clone's HEAD, whose",
        "  `travdata/` and `pyproject.toml` were those of this commit (`bench/paper_records.py` refuses otherwise).",
        "- Environments (record sets): stages rebuilt on another CPU or under another MuJoCo are other data, so every",
        "  study comes from one set, all its arms trained on the same rebuilt stages:",
    ]
    for folder in sorted({s.set_folder for s in studies.values()}):
        lines.append("  " + _environment_line(next(s for s in studies.values() if s.set_folder == folder)))
    lines += [
        "- The reruns ran over several working sessions (a session's machine keeps only the repository), two runs",
        "  at a time on the 2 cores; Stages 2-3 were rebuilt in each session and checked against the set's",
        "  checksums before any new record was saved.",
        "",
        "| study | record set | seeds | runs | wall time per run (its record's seconds: training and scoring, with a "
        "second run beside it and any pause of the reruns included) |",
        "|---|---|---|---|---|",
    ]
    for study in studies.values():
        lines.append(f"| {study.name} | `{study.set_folder.name}` | {study.results['seeds']} | "
                     f"{len(study.results['runs'])} | "
                     f"{_minutes_by_method(study.results, run_seconds(study.set_folder))} |")
    notes = [f"- {s.name}: {s.results['note']}" for s in studies.values() if s.results.get("note")]
    if "estimator" in studies:
        notes.append("- estimator: each arm's training-scene return counts r_terrain = -T of its own estimator (mean T "
                     "of its relabelled data in Stage 3's lines), so the learning-curve areas do not compare the "
                     "arms; the test-scene scores (budget curves, claims) do. Reports written from afbe830 on say so.")
    if notes:
        lines += ["", *notes]
    return "\n".join(lines) + "\n"


def study_section(study: SavedStudy) -> str:
    """The study's report.md, its title dropped and its headings one level down, figure links replaced."""
    body, noted = [], False
    for line in study.report.splitlines():
        if line.startswith("# "):
            continue
        if IMAGE.match(line):
            if not noted:
                body.append("_(figures: written into OUT/<study>/ by the run, not kept in the repository)_")
                noted = True
            continue
        body.append("#" + line if line.startswith("#") else line)
    return f"\n## Study `{study.name}` (record set `{study.set_folder.name}`)\n\n" + "\n".join(body).strip() + "\n"


def summary(studies: dict[str, SavedStudy]) -> str:
    """One row per claim: effect in % [CI] beside the paper's, Holm p, power line, verdict."""
    rows = ["| study | claim | paper | effect % [95 % CI] | p (Holm) | MDE vs paper-sized | verdict |",
            "|---|---|---|---|---|---|---|"]
    for name, study in studies.items():
        for c in study.results["statistics"]["claims"]:
            if c["study"] != name:
                continue
            e = c["effect_pct"]
            paper = "direction only" if c.get("paper_effect_pct") is None else (
                f"{'≥ ' if c.get('paper_at_least') else ''}{c['paper_effect_pct']:.0f} %")
            effect = "-" if e is None or e.get("estimate") is None else (
                f"{e['estimate']:.0f} [{e['ci_low']:.0f}, {e['ci_high']:.0f}]")
            p = "-" if c.get("p_holm") is None else f"{c['p_holm']:.2g}"
            power = "-" if c.get("mde") is None or c.get("paper_sized_effect") is None else (
                f"{c['mde']:.3g} vs {c['paper_sized_effect']:.3g}")
            rows.append(f"| {name} | {c['claim']} | {paper} | {effect} | {p} | {power} | {c['verdict']} |")
    return "\n".join(rows) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--out", dest="target", type=Path, default=ROOT / "bench" / "benchmark_paper.md")
    parser.add_argument("--summary", action="store_true", help="print the README's claim table instead")
    args = parser.parse_args()
    studies = saved_studies()
    if not studies:
        raise SystemExit(f"paper_report: no saved study in {RECORDS}/<set>/studies/ (bench/paper_records.py save)")
    if args.summary:
        print(summary(studies), end="")
        return
    text = header(studies) + "".join(study_section(s) for s in studies.values())
    tmp = args.target.with_name(args.target.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(args.target)
    print(f"paper_report: {', '.join(studies)} -> {args.target}")


if __name__ == "__main__":
    main()
