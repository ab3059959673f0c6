"""results.json's schema: a document built by the benchmark's own functions from per-goal episode records
validates, carries claims with tests and power, versions and `$schema`; broken ones are refused; report.md
renders its CIs and p-values."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
from travdata.schemas import validate

from travdata.errors import ConfigError
from travdata.eval.benchmark.envs import TEST_SCENES
from travdata.eval.benchmark.evaluation import evaluation_design, missing_metrics, scene_means
from travdata.eval.benchmark.profile import get_profile
from travdata.eval.benchmark.report import markdown, write_report
from travdata.eval.benchmark.runner import RESULTS_FORMAT, RESULTS_SCHEMA, finite_json, provenance_fields
from travdata.eval.benchmark.stats import StatsSettings, summarise
from travdata.eval.benchmark.studies import study_cells


def _episodes(rng: np.random.Generator, goals: list, speed: float) -> list[dict]:
    out = []
    for k, goal in enumerate(goals):
        success = bool(rng.random() < 0.6)
        end = goal if success else [goal[0] / 2, goal[1] / 2]
        out.append(
            {
                "goal_index": k,
                "goal": goal,
                "start": [0.0, 0.0],
                "eval_seed": 50_000 + k,
                "success": float(success),
                "time_s": 20.0,
                "path_length_m": float(speed * 20 + rng.normal(0, 0.5)),
                "speed_m_s": speed,
                "trav_cost_s": float(rng.uniform(0, 3)),
                "collisions": float(rng.integers(0, 4)),
                "contacts_s": [[1.0, 1.2], [1.6, 1.8]],
                "fallen": False,
                "trajectory": [[0.0, 0.0], end],
            }
        )
    return out


def make_doc(seeds: int, goals: int = 3) -> dict:
    """A methods-study results document as run_benchmark assembles it, from synthetic episode records."""
    rng = np.random.default_rng(0)
    profile = get_profile("tiny").with_overrides(eval_goals=goals)
    design = evaluation_design(profile)
    runs = []
    for cell in study_cells("methods"):
        for s in range(seeds):
            scenes = {}
            for scene in TEST_SCENES:
                eps = _episodes(rng, design[scene]["goals"], 0.5 if cell.arm == "rlpd" else 0.4)
                scenes[scene] = {**scene_means(eps), "episodes": eps}
            runs.append(
                {
                    "run_id": f"{cell.method}-s{s}",
                    "spec": {**cell.factors(), "seed": s},
                    "learner_config": {"kind": cell.method, "fields": {}},
                    "offline_transitions": 20,
                    "obs_dim": 8,
                    "curve": [
                        {"charts/env_steps": float(x), "eval/return": float(rng.normal(x / 10))} for x in (10, 20)
                    ],
                    "scenes": scenes,
                    "seconds": 1.0,
                    "cells": [{"study": "methods", "arm": cell.arm}],
                }
            )
    doc = {
        "$schema": RESULTS_SCHEMA,
        "format": RESULTS_FORMAT,
        **provenance_fields(),
        "study": "methods",
        "seeds": seeds,
        "executor": "inline",
        "device": "cpu",
        "stage_seed": 0,
        "profile": profile.to_dict(),
        "wall_s": 1.0,
        "stages": {
            "depth_planner": {"path": "x", "seconds": 1.0, "curve": [{"charts/env_steps": 5.0, "eval/return": 2.0}]},
            "logs": [],
        },
        "evaluation": design,
        "runs": runs,
    }
    doc["statistics"] = {**summarise(doc, StatsSettings(n_boot=200)), "notes": missing_metrics(doc)}
    return finite_json(doc)


@pytest.fixture(scope="module")
def doc() -> dict:
    return make_doc(seeds=3)


def test_a_built_document_validates_and_is_plain_json(doc: dict) -> None:
    validate(doc, "benchmark_results", "results.json")
    again = json.loads(json.dumps(doc, allow_nan=False))
    assert again["$schema"] == RESULTS_SCHEMA and {"torch", "mujoco", "lerobot"} <= set(again["versions"])


def test_every_claim_of_the_study_has_a_test_and_a_power_line(doc: dict) -> None:
    claims = doc["statistics"]["claims"]
    assert len(claims) == 15  # 9 RLPD claims of Fig. 14 and 6 of SAC+BC above SAC and BC
    for c in claims:
        assert c["p_value"] is not None and c["p_holm"] >= c["p_value"]
        assert c["power"]["mde"] > 0 and c["power"]["n_seeds"] == 3 and c["power"]["n_goals"] == 3
        assert c["verdict"] == "underpowered"  # 3 seeds: 15 x 2 / 2^3 >= 0.05, whatever the data


@pytest.mark.parametrize(
    ("path", "value"),
    [
        (("$schema",), None),
        (("versions", "torch"), None),
        (("statistics", "claims", 0, "verdict"), "probably"),
        (("evaluation", "dense", "goals"), []),
        (("format",), "travdata.benchmark_results/1"),
    ],
)
def test_a_broken_document_is_refused(doc: dict, path: tuple, value: object) -> None:
    bad = copy.deepcopy(doc)
    parent = bad
    for key in path[:-1]:
        parent = parent[key]
    if value is None:
        del parent[path[-1]]
    else:
        parent[path[-1]] = value
    with pytest.raises(ConfigError, match="benchmark_results schema"):
        validate(bad, "benchmark_results", "results.json")


def test_report_shows_intervals_p_values_and_verdicts(doc: dict) -> None:
    text = markdown(doc)
    rlpd_dense = next(line for line in text.splitlines() if line.startswith("| rlpd | dense | "))
    assert "[" in rlpd_dense and "±" not in rlpd_dense.split("|")[3]
    assert "p (Holm)" in text and "**underpowered**" in text and "needs >= 10 seeds" in text
    assert "correspond to `speed_m_s`, `trav_cost_s` and `collisions`" in text


@pytest.mark.parametrize(("goals", "has_ci"), [(1, False), (3, True)])
def test_one_seed_gives_an_interval_over_goals_and_one_value_none(goals: int, has_ci: bool) -> None:
    one = make_doc(seeds=1, goals=goals)
    speed = next(s for s in one["statistics"]["summaries"] if s["metric"] == "speed_m_s")
    assert (speed["ci_low"] is not None) == has_ci
    row = next(line for line in markdown(one).splitlines() if line.startswith(f"| {speed['arm']} | {speed['scene']} |"))
    assert ("n = 1, no CI" in row) != has_ci and "± 0.00" not in row


def test_report_and_pictures_are_written(doc: dict, tmp_path) -> None:
    written = write_report(doc, tmp_path)
    assert (tmp_path / "report.md").read_text().startswith("# travdata benchmark report")
    assert all(p.stat().st_size > 5000 for p in written if p.suffix == ".png")
    assert "Sample efficiency" in (tmp_path / "report.md").read_text()
