"""`travdata benchmark methods` end to end on the tiny profile: real recording, conversion, relabelling,
training and evaluation; then a resume that reuses everything, and a second study on the process pool."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from travdata.cli.app import app
from travdata.schemas import validate
from typer.testing import CliRunner

from travdata.eval.benchmark import BenchmarkConfig, get_profile, run_benchmark, runs
from travdata.eval.benchmark.run_spec import RunSpec
from travdata.eval.benchmark.runner import RESULTS_FILE, RESULTS_SCHEMA
from travdata.eval.benchmark.runs import TENSORBOARD_RUN_DIR
from travdata.eval.planner import training

runner = CliRunner()
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def methods_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("bench")
    args = [
        "benchmark",
        "methods",
        "--study",
        "methods",
        "--profile",
        "tiny",
        "--seeds",
        "1",
        "--out",
        str(out),
        "--executor",
        "inline",
        "--no-progress",
    ]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    return out


def test_results_follow_the_schema_and_cover_every_method(methods_run: Path) -> None:
    doc = json.loads((methods_run / RESULTS_FILE).read_text())
    validate(doc, "benchmark_results", "results.json")
    assert sorted(r["spec"]["method"] for r in doc["runs"]) == ["bc", "rlpd", "sac", "sac_bc"]
    for run in doc["runs"]:
        assert set(run["scenes"]) == {"sparse", "dense", "unseen"}
        assert run["offline_transitions"] > 10  # recorded, converted and relabelled frames, not a stub
        assert all(len(ep["trajectory"]) > 2 for s in run["scenes"].values() for ep in s["episodes"])
    assert doc["stages"]["depth_planner"]["curve"]
    assert doc["$schema"] == RESULTS_SCHEMA and {"torch", "mujoco", "lerobot", "gymnasium"} <= set(doc["versions"])
    leftovers = [p.name for p in (methods_run / "stages").iterdir() if p.suffix in (".resume", ".partial", ".tmp")]
    assert not leftovers, f"a finished benchmark left resumable or partial state: {leftovers}"


def test_every_run_is_scored_at_half_its_budget_and_the_report_shows_it(methods_run: Path) -> None:
    doc = json.loads((methods_run / RESULTS_FILE).read_text())
    for run in doc["runs"]:
        (half,) = run["budget_scenes"]
        total = doc["profile"]["bc_steps" if run["spec"]["method"] == "bc" else "online_steps"]
        assert half["fraction"] == 0.5 and half["steps"] == total // 2
        assert set(half["scenes"]) == set(run["scenes"]) and all(s["episodes"] for s in half["scenes"].values())
    rows = [r for r in doc["statistics"]["budget_curves"] if r["metric"] == "success"]
    assert sorted(r["arm"] for r in rows) == sorted({c["arm"] for run in doc["runs"] for c in run["cells"]})
    assert all(r["fractions"] == [0.5, 1.0] for r in rows)
    assert "Sample efficiency on the test scenes" in (methods_run / "report.md").read_text()
    assert (methods_run / "methods_budgets.png").stat().st_size > 1000


def test_every_arm_faces_the_same_goals_and_evaluation_seeds(methods_run: Path) -> None:
    doc = json.loads((methods_run / RESULTS_FILE).read_text())
    for scene, design in doc["evaluation"].items():
        for run in doc["runs"]:
            episodes = run["scenes"][scene]["episodes"]
            assert [ep["goal"] for ep in episodes] == design["goals"]
            assert [ep["eval_seed"] for ep in episodes] == design["eval_seeds"]
            assert all("contacts_s" in ep and ep["collisions_merged"] <= ep["collisions"] for ep in episodes)


def test_results_carry_every_claim_with_its_test_and_power(methods_run: Path) -> None:
    doc = json.loads((methods_run / RESULTS_FILE).read_text())
    claims = [c for c in doc["statistics"]["claims"] if c["study"] == "methods"]
    assert len(claims) == 15
    for c in claims:
        assert c["power"]["n_seeds"] == 1 and c["p_value"] is None  # one seed: no seed-level test
        assert c["verdict"] == "underpowered" and "fewer than 2" in c["reason"]
        assert c["advantage"]["estimate"] is not None or c["metric"] != "speed_m_s"


def test_each_run_has_tensorboard_events(methods_run: Path) -> None:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    for run_dir in (methods_run / "runs").iterdir():
        acc = EventAccumulator(str(run_dir / TENSORBOARD_RUN_DIR))
        acc.Reload()
        tags = acc.Tags()["scalars"]
        assert "eval/return" in tags and "test/dense/speed_m_s" in tags
        if not run_dir.name.startswith("bc-"):
            assert any(t.startswith("losses/") for t in tags)


def test_report_has_a_table_claims_and_pictures(methods_run: Path) -> None:
    text = (methods_run / "report.md").read_text()
    assert "## Study: methods" in text and "| rlpd | dense |" in text and "**underpowered**" in text
    assert "n = 1, no CI" in text and "± 0.00" not in text
    for name in ("methods_curves.png", "methods_sparse_trajectories.png", "methods_unseen_trajectories.png"):
        assert (methods_run / name).stat().st_size > 5000


def test_rerun_resumes_without_training(methods_run: Path) -> None:
    before = {p: p.stat().st_mtime_ns for p in (methods_run / "runs").glob("*/result.json")}
    args = [
        "benchmark",
        "methods",
        "--profile",
        "tiny",
        "--out",
        str(methods_run),
        "--executor",
        "inline",
        "--no-progress",
    ]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    after = {p: p.stat().st_mtime_ns for p in (methods_run / "runs").glob("*/result.json")}
    assert before == after and len(after) == 4


def test_data_study_on_the_process_pool_reuses_the_shared_cell(methods_run: Path) -> None:
    args = [
        "benchmark",
        "methods",
        "--study",
        "data",
        "--profile",
        "tiny",
        "--out",
        str(methods_run),
        "--executor",
        "process",
        "--workers",
        "2",
        "--no-progress",
    ]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    doc = json.loads((methods_run / RESULTS_FILE).read_text())
    arms = {c["arm"]: r for r in doc["runs"] for c in r["cells"]}
    assert set(arms) == {"mixed", "human", "depth"}
    assert arms["human"]["offline_transitions"] < arms["mixed"]["offline_transitions"]
    assert len(list((methods_run / "runs").glob("*/result.json"))) == 6  # mixed = the methods study's RLPD run


def test_inputs_study_on_a_local_ray_instance(methods_run: Path) -> None:
    pytest.importorskip("ray", reason="the Ray executor needs `pip install travdata[ray]`")
    args = [
        "benchmark",
        "methods",
        "--study",
        "inputs",
        "--profile",
        "tiny",
        "--out",
        str(methods_run),
        "--executor",
        "ray",
        "--workers",
        "2",
        "--no-progress",
    ]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    doc = json.loads((methods_run / RESULTS_FILE).read_text())
    arms = {c["arm"]: r for r in doc["runs"] for c in r["cells"]}
    assert set(arms) == {"rgbd", "depth", "rgb"}
    dims = {arm: r["obs_dim"] for arm, r in arms.items()}
    state = 8  # velocity, previous action, goal
    assert dims["rgbd"] - state == (dims["depth"] - state) + (dims["rgb"] - state)
    assert all(set(r["scenes"]) == {"sparse", "dense", "unseen"} for r in arms.values())


def test_control_arms_join_the_methods_study_and_reuse_its_runs(methods_run: Path) -> None:
    before = {p: p.stat().st_mtime_ns for p in (methods_run / "runs").glob("*/result.json")}
    config = BenchmarkConfig(out=methods_run, profile=get_profile("tiny"), executor="inline", controls=True)
    doc = run_benchmark(config)
    arms = {c["arm"]: r for r in doc["runs"] for c in r["cells"]}
    assert set(arms) == {"rlpd", "sac", "sac_bc", "bc", "rlpd_no_offline", "sac_rlpd_critic"}
    assert all(p.stat().st_mtime_ns == t for p, t in before.items())  # the paper's arms are reused
    fields = {arm: arms[arm]["learner_config"]["fields"] for arm in ("rlpd", "rlpd_no_offline", "sac_rlpd_critic")}
    assert fields["rlpd_no_offline"] == {**fields["rlpd"], "offline_ratio": 0.0}
    assert fields["sac_rlpd_critic"]["critic_layer_norm"] and fields["sac_rlpd_critic"]["offline_ratio"] == 0.0
    assert fields["sac_rlpd_critic"]["num_qs"] == fields["rlpd"]["num_qs"]
    versus = {c["versus"] for c in doc["statistics"]["comparisons"]}
    assert {"rlpd_no_offline", "sac_rlpd_critic"} <= versus
    assert len([c for c in doc["statistics"]["claims"] if c["study"] == "methods"]) == 15  # claims unchanged
    assert "Controls (extra arms" in (methods_run / "report.md").read_text()


def test_reseeded_stages_give_seed_one_its_own_depth_planner(methods_run: Path) -> None:
    before = {p: p.stat().st_mtime_ns for p in (methods_run / "runs").glob("*/result.json")}
    config = BenchmarkConfig(
        out=methods_run, profile=get_profile("tiny"), study="data", seeds=2, executor="inline", reseed_stages=True
    )
    doc = run_benchmark(config)
    validate(doc, "benchmark_results", "results.json")
    by_seed = {s: [r for r in doc["runs"] if r["spec"]["seed"] == s] for s in (0, 1)}
    assert len(by_seed[0]) == len(by_seed[1]) == 3
    assert all(p.stat().st_mtime_ns == t for p, t in before.items())  # seed 0 keeps the shared stages' runs
    encoders = {s: {r["spec"]["depth_encoder"] for r in runs} for s, runs in by_seed.items()}
    assert len(encoders[0]) == len(encoders[1]) == 1 and encoders[0] != encoders[1]
    human = {
        s: [e["seed"] for e in stages["logs"] if e["demonstrator"] == "human"]
        for s, stages in ((0, doc["stages"]), (1, doc["stages"]["per_stage_seed"]["1"]))
    }
    assert human[0] == [0] and human[1] == [1000]  # the human stand-in's noise follows the stage seed
    assert set(doc["stages"]["per_stage_seed"]) == {"1"}
    assert "Stages per seed" in (methods_run / "report.md").read_text()


@pytest.mark.parametrize("method", ["rlpd", "bc"])
def test_interrupted_run_resumes_to_the_uninterrupted_result(
    methods_run: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, method: str
) -> None:
    doc = json.loads((methods_run / RESULTS_FILE).read_text())  # the last study's; every run folder has its spec
    done = [json.loads(p.read_text()) for p in sorted((methods_run / "runs").glob("*/result.json"))]
    run = next(r for r in done if r["spec"]["method"] == method and r["spec"]["inputs"] == "rgbd")
    profile = {**doc["profile"], "curve_points": 2, "online_steps": 24, "bc_steps": 24}
    spec = RunSpec.from_dict({**run["spec"], "profile": profile})
    whole = runs.run_job(spec, str(tmp_path / "whole"))
    assert whole["spec"] == run["spec"]  # result.json's spec: the RunSpec's fields without the profile

    real = training.save_state

    def crash_after_first(*args, **kwargs) -> None:
        real(*args, **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(training, "save_state", crash_after_first)
    with pytest.raises(KeyboardInterrupt):
        runs.run_job(spec, str(tmp_path / "resumed"))
    saved = json.loads((tmp_path / "resumed" / "checkpoint" / "state.json").read_text())
    assert saved["chunk"] == 1 and saved["extra"]["resumes"] == 0
    monkeypatch.setattr(training, "save_state", real)
    resumed = runs.run_job(spec, str(tmp_path / "resumed"))
    # Its time counts the first call up to the checkpoint as well as the second one.
    assert (whole["resumes"], resumed["resumes"]) == (0, 1)
    assert resumed["seconds"] > saved["extra"]["seconds"] > 0
    assert len(resumed["curve"]) == 2
    assert resumed["curve"] == whole["curve"]
    assert resumed["scenes"] == whole["scenes"]
    # The score at half the budget was taken before the interruption and carried through the checkpoint.
    assert [b["fraction"] for b in whole["budget_scenes"]] == [0.5] and whole["budget_scenes"][0]["steps"] == 12
    assert resumed["budget_scenes"] == whole["budget_scenes"]
    assert not (tmp_path / "resumed" / "checkpoint").exists()
