"""bench/paper_report.py: the assembled paper report keeps each study's report as written, drops only its figure
links, and says which code and which environment (record set) produced it; the summary lists every claim with its
verdict."""

from __future__ import annotations

import gzip
import json
from pathlib import Path

import pytest
from helpers.bench_script import load_bench_script

SET = "xeon-avx-512-0123abcd"


@pytest.fixture
def report(tmp_path, monkeypatch):
    module = load_bench_script("paper_report")
    records = tmp_path / "paper_runs"
    (records / SET / "records").mkdir(parents=True)
    environment = {"cpu": "Test CPU", "versions": {"torch": "2.11.0", "mujoco": "4.0.1"}}
    (records / SET / "manifest.json").write_text(json.dumps({"code_commit": "0123456789abcdef",
                                                             "environment": environment}))
    doc = {"run_id": "rlpd-s0-x", "seconds": 1440.0}
    (records / SET / "records" / "rlpd-s0-x.json.gz").write_bytes(gzip.compress(json.dumps(doc).encode()))
    monkeypatch.setattr(module, "RECORDS", records)
    return module


def _claim(claim: str, verdict: str, paper_pct: float | None) -> dict:
    return {"study": "methods", "claim": claim, "verdict": verdict, "paper_effect_pct": paper_pct,
            "paper_at_least": True, "effect_pct": {"estimate": 31.2, "ci_low": 19.4, "ci_high": 44.0},
            "p_holm": 0.0834, "mde": 0.0649, "paper_sized_effect": 0.0527}


def _study(records: Path) -> None:
    """A methods study as `paper_records.py save` keeps it in the set."""
    folder = records / SET / "studies" / "methods"
    folder.mkdir(parents=True)
    results = {
        "seeds": 5,
        "machine": {"cpus": 2, "memory_bytes": 24 * 2**30, "platform": "Linux-test"},
        "versions": {"travdata": "0.1.0", "torch": "2.11.0"},
        "runs": [{"run_id": "rlpd-s0-x", "spec": {"method": "rlpd"}, "seconds": 5.0},
                 {"run_id": "bc-s0-y", "spec": {"method": "bc"}, "seconds": 360.0}],
        "statistics": {"claims": [_claim("speed(rlpd) > speed(bc) in dense", "underpowered", 14.0),
                                  _claim("speed(sac_bc) > speed(sac) in dense", "not reproduced", None)]},
    }
    (folder / "results.json.gz").write_bytes(gzip.compress(json.dumps(results).encode()))
    (folder / "report.md").write_text(
        "# travdata benchmark report\n\nProfile `paper`.\n\n## Study: methods\n\n| a | b |\n|---|---|\n| 1 | 2 |\n\n"
        "![learning curves](methods_curves.png)\n![dense](methods_dense_trajectories.png)\n"
    )


def test_the_assembled_report_keeps_the_study_report_and_says_what_produced_it(report, tmp_path, monkeypatch):
    _study(report.RECORDS)
    target = tmp_path / "benchmark_paper.md"
    monkeypatch.setattr("sys.argv", ["paper_report.py", "--out", str(target)])
    report.main()
    text = target.read_text()
    assert not list(tmp_path.glob("*.tmp"))
    assert "commit 0123456789" in text and "Test CPU, 2 CPUs, 24 GiB" in text and "mujoco 4.0.1" in text
    assert f"| methods | `{SET}` | 5 | 2 |" in text and f"## Study `methods` (record set `{SET}`)" in text
    # The record's seconds win over results.json's (a restored run's results.json keeps its first session's).
    assert "rlpd 24-24 min (1 runs)" in text and "bc 6-6 min (1 runs)" in text
    assert "### Study: methods" in text and "| 1 | 2 |" in text and "# travdata benchmark report" not in text
    assert ".png" not in text and text.count("figures: written into OUT") == 1


def test_a_study_held_by_two_sets_is_reported_from_the_one_with_more_runs(report):
    _study(report.RECORDS)
    other = report.RECORDS / "epyc-9999" / "studies" / "methods"
    other.mkdir(parents=True)
    (other.parent.parent / "manifest.json").write_text(json.dumps({"code_commit": "0123456789abcdef"}))
    (other / "report.md").write_text("# partial\n")
    one_run = {"seeds": 1, "runs": [{"run_id": "bc-s0-z", "spec": {"method": "bc"}}], "statistics": {"claims": []}}
    (other / "results.json.gz").write_bytes(gzip.compress(json.dumps(one_run).encode()))
    assert report.saved_studies()["methods"].set_folder.name == SET


def test_the_summary_lists_every_claim_with_its_verdict_and_power_line(report):
    _study(report.RECORDS)
    rows = report.summary(report.saved_studies()).splitlines()
    assert len(rows) == 4
    assert rows[2] == ("| methods | speed(rlpd) > speed(bc) in dense | ≥ 14 % | 31 [19, 44] | 0.083 | "
                       "0.0649 vs 0.0527 | underpowered |")
    assert "| direction only |" in rows[3] and rows[3].endswith("| not reproduced |")


def test_no_saved_study_is_one_line(report, monkeypatch):
    monkeypatch.setattr("sys.argv", ["paper_report.py"])
    with pytest.raises(SystemExit, match="no saved study"):
        report.main()
