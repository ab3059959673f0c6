"""Benchmark building blocks: content-addressed stages, online T, progress, reports."""

from __future__ import annotations

import json
import pickle
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from travdata.errors import ConfigError
from travdata.eval.benchmark.adapters import OnlineTerrainCost
from travdata.eval.benchmark.paper import PAPER_CLAIMS, Claim
from travdata.eval.benchmark.profile import get_profile
from travdata.eval.benchmark.progress import REPORT_EVERY, ProgressEvent, RunProgress
from travdata.eval.benchmark.report import _curve_lines, fmt_interval
from travdata.eval.benchmark.run_spec import ARTIFACTS, RunSpec
from travdata.eval.benchmark.runs import write_tensorboard
from travdata.eval.benchmark.store import MARKER, StageStore
from travdata.eval.benchmark.studies import Cell
from travdata.io.worker_pool import run_jobs


def test_stage_is_built_once_and_reused(tmp_path: Path) -> None:
    store = StageStore(tmp_path)
    calls = []

    def build(out: Path) -> dict:
        calls.append(out)
        (out / "artifact.txt").write_text("x")
        return {"n": 1}

    first, marker = store.run("s", {"a": 1}, build)
    again, _ = store.run("s", {"a": 1}, build)
    assert first == again and len(calls) == 1 and marker["extra"] == {"n": 1}
    assert (first / "artifact.txt").read_text() == "x"


@pytest.mark.parametrize("other", [{"a": 2}, {"a": 1, "b": 0}])
def test_stage_key_change_rebuilds(tmp_path: Path, other: dict) -> None:
    store = StageStore(tmp_path)
    a, _ = store.run("s", {"a": 1}, lambda out: None)
    b, _ = store.run("s", other, lambda out: None)
    assert a != b and (b / MARKER).exists()


def test_interrupted_stage_is_not_taken_as_done(tmp_path: Path) -> None:
    store = StageStore(tmp_path)

    def crash(out: Path) -> None:
        (out / "half.txt").write_text("half")
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        store.run("s", {"a": 1}, crash)
    assert not store.done("s", {"a": 1})
    path, _ = store.run("s", {"a": 1}, lambda out: None)
    assert not (path / "half.txt").exists()


def test_online_tracking_cost_is_the_command_velocity_gap() -> None:
    from travdata.label.compose import TrackSpec
    from travdata.label.estimator_file import EstimatorFile
    from travdata.sim.camera import CameraConfig
    from travdata.sim.planner_env import PlannerEnv, PlannerEnvConfig

    cost = OnlineTerrainCost(EstimatorFile(method="tracking", track=TrackSpec()))
    env = PlannerEnv(PlannerEnvConfig(camera=CameraConfig(width=16, height=12), n_depth=1, n_rgb=0))
    env.reset(seed=0)
    for _ in range(3):
        env.step(np.array([0.2, 0.0, 0.0], np.float32))
        t = cost(env.world, env.world.controller.command)
        gap = np.linalg.norm(env.world.controller.command[:2] - env.world.body_velocity()[:2])
        assert t == pytest.approx(gap, rel=1e-6)
    env.close()


@pytest.mark.parametrize(
    ("interval", "expected"),
    [
        ({"estimate": 0.5, "ci_low": None, "ci_high": None, "n_seeds": 1, "n_goals": 1}, "0.50 (n = 1, no CI)"),
        ({"estimate": 0.5, "ci_low": 0.4, "ci_high": 0.61, "n_seeds": 1, "n_goals": 3}, "0.50 [0.40, 0.61]"),
        ({"estimate": None, "ci_low": None, "ci_high": None, "n_seeds": 0, "n_goals": 0}, "-"),
    ],
)
def test_report_never_shows_a_zero_spread_for_one_value(interval: dict, expected: str) -> None:
    assert fmt_interval(interval) == expected


@pytest.mark.parametrize(("study", "warned"), [("estimator", True), ("methods", False)])
def test_learning_curve_areas_warn_where_arms_are_scored_by_different_rewards(study: str, warned: bool) -> None:
    # The estimator study's arms train on r_terrain from their own estimators, so their returns do not compare.
    auc = {"estimate": 90.0, "ci_low": 80.0, "ci_high": 100.0, "n_seeds": 5, "n_goals": 1}
    rows = [{"study": study, "arm": "a", "auc": auc},
            {"study": study, "arm": "b", "auc": auc, "versus": "a", "advantage_of_reference": auc, "p_value": 0.04}]
    text = "\n".join(_curve_lines({"learning_curves": rows}, study))
    assert "| b | 90.00 [80.00, 100.00] | 90.00 [80.00, 100.00] | 0.04 |" in text
    assert ("do not compare the arms" in text) is warned


def test_paper_claims_carry_the_stated_magnitudes() -> None:
    by_id = {c.id: c for c in PAPER_CLAIMS}
    assert len(by_id) == len(PAPER_CLAIMS)  # ids are unique
    assert by_id["methods/dense/collisions/rlpd>bc"].paper_pct == 40.0
    assert by_id["estimator/dense/trav_cost_s/ours>sysid"].paper_pct == 18.0
    assert by_id["estimator/sparse/trav_cost_s/ours>tracking"].paper_pct == pytest.approx(29.0, abs=0.1)
    assert by_id["inputs/unseen/trav_cost_s/rgbd>depth"].relative_to == "better"
    assert by_id["data/sparse/speed_m_s/mixed>human"].paper_pct == pytest.approx(17.4, abs=0.1)
    assert (
        "methods/dense/speed_m_s/sac_bc>sac" in by_id and "inputs/unseen/collisions/rgbd>rgb-vs-sparse+dense" in by_id
    )


def test_claim_refuses_an_unknown_reference() -> None:
    with pytest.raises(ConfigError, match="relative_to"):
        Claim("methods", "dense", "speed_m_s", "rlpd", "sac", 10.0, relative_to="mean")


def test_tensorboard_events_hold_the_curve_and_test_metrics(tmp_path: Path) -> None:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    result = {
        "spec": {"method": "sac"},
        "curve": [
            {"charts/env_steps": 10.0, "eval/return": 1.0, "losses/critic": 0.5},
            {"charts/env_steps": 20.0, "eval/return": 2.0, "losses/critic": 0.25},
        ],
        "scenes": {"dense": {"speed_m_s": 0.4, "trav_cost_success_s": None, "episodes": []}},
        "budget_scenes": [{"fraction": 0.5, "steps": 10, "scenes": {"dense": {"speed_m_s": 0.3, "episodes": []}}}],
    }
    out = write_tensorboard(result, tmp_path / "tb")
    acc = EventAccumulator(str(out))
    acc.Reload()
    assert [(e.step, e.value) for e in acc.Scalars("eval/return")] == [(10, 1.0), (20, 2.0)]
    assert [e.value for e in acc.Scalars("losses/critic")] == [0.5, 0.25]
    assert [(e.step, round(e.value, 3)) for e in acc.Scalars("test/dense/speed_m_s")] == [(10, 0.3), (20, 0.4)]
    assert not (tmp_path / "tb.tmp").exists()


def test_profile_overrides_refuse_unknown_fields() -> None:
    with pytest.raises(ConfigError, match="unknown profile fields"):
        get_profile("quick").with_overrides(online_stepz=3)


@pytest.mark.parametrize(
    ("overrides", "fragment"),
    [
        ({"curve_points": 3, "budget_fractions": (0.5,)}, "chunk's end"),
        ({"budget_fractions": (0.5, 0.25)}, "increase strictly"),
        ({"budget_fractions": (1.0,)}, "between 0 and 1"),
        ({"budget_fractions": (float("nan"),)}, "numbers between 0 and 1"),
    ],
)
def test_budget_fractions_must_end_a_curve_chunk(overrides: dict, fragment: str) -> None:
    with pytest.raises(ConfigError, match=fragment):
        get_profile("quick").with_overrides(**overrides)


def test_budget_fractions_map_to_finished_chunks() -> None:
    from travdata.eval.benchmark.profile import budget_chunks

    assert budget_chunks(get_profile("quick")) == {1: 0.25, 2: 0.5}  # 4 curve points
    assert budget_chunks(get_profile("paper")) == {3: 0.25, 6: 0.5}  # 12 curve points
    assert budget_chunks(get_profile("quick").with_overrides(budget_fractions=())) == {}


def test_config_file_is_validated(tmp_path: Path) -> None:
    from travdata.eval.benchmark.profile import config_overrides

    good = tmp_path / "good.yaml"
    good.write_text("online_steps: 50\nhidden: [16, 16]\n")
    assert config_overrides(good) == {"online_steps": 50, "hidden": (16, 16)}
    bad = tmp_path / "bad.yaml"
    bad.write_text(json.dumps({"online_step": 50}))
    with pytest.raises(ConfigError, match="benchmark_config schema"):
        config_overrides(bad)


def test_cli_runs_as_a_real_subprocess_and_refuses_an_unknown_study(tmp_path: Path) -> None:
    import subprocess
    import sys

    cmd = [sys.executable, "-m", "travdata.cli.app", "benchmark", "methods", "--study", "nope", "--out", str(tmp_path)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
    # --study is a choice: Typer refuses it before any work, naming the option and the value.
    assert done.returncode == 2 and "'nope'" in done.stderr and "--study" in done.stderr


def test_benchmark_config_refuses_an_unknown_seed_test(tmp_path: Path) -> None:
    from travdata.eval.benchmark.runner import SEED_TESTS, BenchmarkConfig
    from travdata.eval.benchmark.stats.claims import TESTS

    assert SEED_TESTS == TESTS  # the CLI-side list and the statistics' own agree
    with pytest.raises(ConfigError, match="not one of"):
        BenchmarkConfig(out=tmp_path, profile=get_profile("tiny"), executor="inline", test="bayes")
    assert not any(tmp_path.iterdir())


def _spec(cell: Cell = Cell("methods", "sac", method="sac"), seed: int = 1, **changes: Any) -> RunSpec:
    profile = changes.pop("profile", get_profile("tiny"))
    upstream = changes.pop("upstream", {"stage": "embeddings", "version": 1})
    artifacts = {name: f"/data/stages/{name}.bin" for name in ARTIFACTS}
    return RunSpec.build(cell, seed, profile, artifacts, upstream, **changes)


def test_run_spec_travels_as_json_and_pickle_and_result_json_keeps_it_without_the_profile() -> None:
    spec = _spec(device="cuda:0")
    data = json.loads(json.dumps(spec.to_dict()))
    assert RunSpec.from_dict(data) == spec == pickle.loads(pickle.dumps(spec))
    stored = spec.to_dict(with_profile=False)
    assert list(stored) == [k for k in data if k != "profile"]
    assert stored["method"] == "sac" and stored["seed"] == 1 and stored["device"] == "cuda:0"
    assert stored["relabelled"] == "/data/stages/relabelled.bin"


@pytest.mark.parametrize(
    ("changes", "same_id"),
    [
        ({"device": "cuda"}, True),  # where a run trains does not change its numbers
        ({"profile": get_profile("tiny").with_overrides(name="renamed")}, True),
        ({"profile": get_profile("tiny").with_overrides(online_steps=41)}, False),
        ({"upstream": {"stage": "embeddings", "version": 2}}, False),
        ({"seed": 2}, False),
        ({"cell": Cell("estimator", "sac", method="sac", estimator="tracking")}, False),
    ],
)
def test_run_id_names_the_run_and_changes_with_what_its_result_depends_on(changes: dict, same_id: bool) -> None:
    base, other = _spec(), _spec(**changes)
    assert base.run_id.startswith(base.label + "-") and other.run_id.startswith(other.label + "-")
    assert (other.run_id == base.run_id) is same_id


@pytest.mark.parametrize(
    ("change", "fragment"),
    [({"method": "ppo"}, "unknown method"), ({"inputs": "lidar"}, "unknown inputs"), ({"seed": -1}, "seed")],
)
def test_run_spec_refuses_what_a_run_cannot_train(change: dict, fragment: str) -> None:
    with pytest.raises(ConfigError, match=fragment):
        RunSpec.from_dict({**_spec().to_dict(), **change})


def test_run_spec_from_dict_names_unknown_and_missing_fields() -> None:
    data = {**_spec().to_dict(), "colour": "rgb"}
    del data["embeddings"]
    with pytest.raises(ConfigError, match=r"unknown fields \['colour'\], missing \['embeddings'\]"):
        RunSpec.from_dict(data)


def _count_to(run_id: str, total: int, queue: Any) -> int:
    progress = RunProgress(run_id, total, queue)
    for _ in range(total):
        progress.step()
    progress.finish()
    return total


@pytest.mark.parametrize("executor", ["inline", "process"])
def test_a_runs_progress_reaches_the_driver_as_progress_events(executor: str) -> None:
    events: list[ProgressEvent] = []
    failures = run_jobs(_count_to, [("a", 23), ("b", 5)], executor, 2, events.append, lambda index, result: None)
    assert not failures
    a = [e.completed for e in events if e.run_id == "a"]
    assert a == [*range(REPORT_EVERY, 23, REPORT_EVERY), 23, 23]  # every REPORT_EVERY units, the end, the finish
    assert all(isinstance(e, ProgressEvent) and e.total == (23 if e.run_id == "a" else 5) for e in events)
    assert pickle.loads(pickle.dumps(events[0])) == events[0]
