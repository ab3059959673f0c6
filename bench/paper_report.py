"""Assemble bench/benchmark_paper.md from the paper-profile reruns and print the README's claim summary.

`bash bench/paper_reruns.sh OUT` leaves each finished study's report in OUT/<study>/ (report.md, results.json).
This script writes one markdown file: a header that says what produced the numbers (the records' code commit,
the machine, seeds per study, the runs' own training-and-scoring time from their records, since a study's
`wall_s` covers only its last, resumed call), then each finished study's report as the benchmark wrote it
(figures are not kept in the repository; their links are replaced by a note). With `--summary` it prints a
markdown table of every claim's verdict for the README instead.

Usage: python bench/paper_report.py OUT [--out bench/benchmark_paper.md] [--summary]
"""

from __future__ import annotations

import argparse
import gzip
import json
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RECORDS = ROOT / "bench" / "paper_runs"
STUDIES = ("methods", "estimator", "inputs", "data")
IMAGE = re.compile(r"^!\[[^\]]*\]\([^)]*\.png\)\s*$")


def finished_studies(out: Path) -> dict[str, dict]:
    """Study name -> its results.json, for the studies whose report OUT/<study>/ holds."""
    found = {}
    for study in STUDIES:
        results = out / study / "results.json"
        if results.exists() and (out / study / "report.md").exists():
            found[study] = json.loads(results.read_text())
    return found


def run_seconds() -> dict[str, float]:
    """Run id -> the seconds its record says it took (training, its budget-fraction scoring, checkpoints)."""
    seconds = {}
    for record in sorted((RECORDS / "records").glob("*.json.gz")):
        doc = json.loads(gzip.decompress(record.read_bytes()))
        seconds[doc["run_id"]] = float(doc["seconds"])
    return seconds


def _minutes_by_method(results: dict, seconds: dict[str, float]) -> str:
    """'rlpd 24-61 min (5 runs), ...' for the runs of one study (the records' seconds, else results.json's)."""
    by_method: dict[str, list[float]] = {}
    for run in results["runs"]:
        s = seconds.get(run["run_id"], float(run.get("seconds", 0.0)))
        by_method.setdefault(run["spec"]["method"], []).append(s / 60.0)
    return ", ".join(f"{m} {min(v):.0f}-{max(v):.0f} min ({len(v)} runs)" for m, v in by_method.items())


def header(studies: dict[str, dict], seconds: dict[str, float]) -> str:
    manifest = json.loads((RECORDS / "manifest.json").read_text())
    first = next(iter(studies.values()))
    machine = first["machine"]
    lines = [
        "# Measured: `travdata benchmark methods`, paper profile (issue 14's reruns)",
        "",
        "Numbers from real training and evaluation; nothing below each study's heading is hand-written: each is the",
        "`report.md` that `bash bench/paper_reruns.sh OUT` left in OUT/<study>/ (`travdata benchmark methods --study",
        "STUDY --seeds N --profile paper --test t --workers 2 --out OUT`), assembled by `python bench/paper_report.py",
        "OUT`. The figures those reports link are written into OUT and not kept in the repository.",
        "",
        f"- travdata's code: commit {manifest['code_commit'][:10]} (the runs' records and the stage checksums are in",
        "  `bench/paper_runs/`). The commit each report names is the rerun clone's HEAD, whose `travdata/` and",
        "  `pyproject.toml` were those of this commit (`bench/paper_records.py` refuses to restore or save otherwise).",
        f"- Machine: {manifest.get('cpu', 'unknown')}, {machine['cpus']} CPUs, "
        f"{machine['memory_bytes'] / 2**30:.0f} GiB, no GPU; {machine['platform']}.",
        f"- Versions: {', '.join(f'{k} {v}' for k, v in first['versions'].items())}.",
        "- The reruns ran over several working sessions (a session's machine keeps only the repository), two runs",
        "  at a time on the 2 cores; Stages 2-3 were rebuilt in each session and checked against the recorded",
        "  checksums before any new record was saved.",
        "",
        "| study | seeds | runs | wall time per run (its record's seconds: training and scoring, with a second run "
        "beside it and any pause of the reruns included) |",
        "|---|---|---|---|",
    ]
    for study, results in studies.items():
        lines.append(f"| {study} | {results['seeds']} | {len(results['runs'])} | "
                     f"{_minutes_by_method(results, seconds)} |")
    return "\n".join(lines) + "\n"


def study_section(out: Path, study: str) -> str:
    """The study's report.md, its title dropped and its headings one level down, figure links replaced."""
    text = (out / study / "report.md").read_text().splitlines()
    body, noted = [], False
    for line in text:
        if line.startswith("# "):
            continue
        if IMAGE.match(line):
            if not noted:
                body.append("_(figures: written into OUT/<study>/ by the run, not kept in the repository)_")
                noted = True
            continue
        body.append("#" + line if line.startswith("#") else line)
    return f"\n## Study `{study}` (report of OUT/{study}/)\n\n" + "\n".join(body).strip() + "\n"


def summary(studies: dict[str, dict]) -> str:
    """One row per claim: effect in % [CI] beside the paper's, Holm p, power line, verdict."""
    rows = ["| study | claim | paper | effect % [95 % CI] | p (Holm) | MDE vs paper-sized | verdict |",
            "|---|---|---|---|---|---|---|"]
    for study, results in studies.items():
        for c in results["statistics"]["claims"]:
            if c["study"] != study:
                continue
            e = c["effect_pct"]
            paper = "direction only" if c.get("paper_effect_pct") is None else (
                f"{'≥ ' if c.get('paper_at_least') else ''}{c['paper_effect_pct']:g} %")
            effect = "-" if e is None or e.get("estimate") is None else (
                f"{e['estimate']:.0f} [{e['ci_low']:.0f}, {e['ci_high']:.0f}]")
            p = "-" if c.get("p_holm") is None else f"{c['p_holm']:.2g}"
            power = "-" if c.get("mde") is None or c.get("paper_sized_effect") is None else (
                f"{c['mde']:.3g} vs {c['paper_sized_effect']:.3g}")
            rows.append(f"| {study} | {c['claim']} | {paper} | {effect} | {p} | {power} | {c['verdict']} |")
    return "\n".join(rows) + "\n"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("out", type=Path, help="the reruns' output folder (bench/paper_reruns.sh OUT)")
    parser.add_argument("--out", dest="target", type=Path, default=ROOT / "bench" / "benchmark_paper.md")
    parser.add_argument("--summary", action="store_true", help="print the README's claim table instead")
    args = parser.parse_args()
    studies = finished_studies(args.out)
    if not studies:
        raise SystemExit(f"paper_report: no finished study in {args.out} (OUT/<study>/report.md and results.json)")
    if args.summary:
        print(summary(studies), end="")
        return
    text = header(studies, run_seconds()) + "".join(study_section(args.out, s) for s in studies)
    tmp = args.target.with_name(args.target.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(args.target)
    print(f"paper_report: {', '.join(studies)} -> {args.target}")


if __name__ == "__main__":
    main()
