"""Stage 2 (the depth planner) resumes from its last learning-curve chunk and ends where an uninterrupted run does."""

from __future__ import annotations

from pathlib import Path

import pytest

from travdata.eval.agents import load_learner
from travdata.eval.benchmark import depth_planner
from travdata.eval.benchmark.profile import get_profile
from travdata.eval.planner import load_state, training

pytestmark = pytest.mark.slow


def test_interrupted_depth_planner_resumes_to_the_uninterrupted_result(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    profile = get_profile("tiny").with_overrides(depth_steps=24, depth_start_steps=8, curve_points=2)
    (tmp_path / "whole").mkdir()
    whole = depth_planner.train_depth_planner(tmp_path / "whole", profile, seed=3, resume_dir=tmp_path / "whole.r")

    real = training.save_state

    def crash_after_first(*args, **kwargs) -> None:
        real(*args, **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(training, "save_state", crash_after_first)
    out, state_dir = tmp_path / "resumed", tmp_path / "resumed.r"
    out.mkdir()
    with pytest.raises(KeyboardInterrupt):
        depth_planner.train_depth_planner(out, profile, seed=3, resume_dir=state_dir)
    saved = load_state(state_dir, "cpu")
    assert saved is not None and saved.chunk == 1 and saved.online is not None and len(saved.online) == 12
    monkeypatch.setattr(training, "save_state", real)
    steps = []
    resumed = depth_planner.train_depth_planner(
        out, profile, seed=3, on_step=lambda: steps.append(1), resume_dir=state_dir
    )
    assert len(resumed["curve"]) == 2
    assert resumed["curve"] == whole["curve"]
    assert resumed["depth_encoder_digest"] == whole["depth_encoder_digest"]
    assert len(steps) == 24  # 12 replayed for the progress bar on resume, 12 trained


def _script_eval_returns(monkeypatch: pytest.MonkeyPatch, returns: list[float]) -> None:
    """Make the chunks' evaluations score `returns` in turn (the training itself is real)."""
    real = training.run_online
    scripted = iter(returns)

    def run_online(*args, **kwargs):
        points = real(*args, **kwargs)
        points[-1]["eval/return"] = next(scripted)
        return points

    monkeypatch.setattr(training, "run_online", run_online)


def _record_learner_steps(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Gradient-update counts of the learner after each chunk, in chunk order."""
    real, steps = training.save_state, []

    def save_state(ckpt, state, *args, **kwargs) -> None:
        steps.append(state.learner.steps)
        real(ckpt, state, *args, **kwargs)

    monkeypatch.setattr(training, "save_state", save_state)
    return steps


def test_depth_planner_keeps_its_best_evaluated_chunk_not_its_last(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    profile = get_profile("tiny").with_overrides(
        depth_steps=24, depth_start_steps=4, curve_points=3, budget_fractions=()
    )
    _script_eval_returns(monkeypatch, [1.0, 5.0, 2.0])
    steps = _record_learner_steps(monkeypatch)
    result = depth_planner.train_depth_planner(tmp_path, profile, seed=3)
    assert [p["eval/return"] for p in result["curve"]] == [1.0, 5.0, 2.0]
    assert result["kept_chunk"] == 1 and result["kept_eval_return"] == 5.0
    assert len(set(steps)) == 3  # the learner changed between chunks, so the kept one is recognisable
    assert load_learner(tmp_path / depth_planner.PLANNER_DIR).steps == steps[1]


def test_a_resumed_depth_planner_keeps_the_best_chunk_from_before_the_interruption(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    profile = get_profile("tiny").with_overrides(
        depth_steps=24, depth_start_steps=4, curve_points=3, budget_fractions=()
    )
    _script_eval_returns(monkeypatch, [5.0, 1.0, 2.0])
    steps = _record_learner_steps(monkeypatch)
    recording = training.save_state

    def crash_after_first(*args, **kwargs) -> None:
        recording(*args, **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(training, "save_state", crash_after_first)
    out, state_dir = tmp_path / "out", tmp_path / "out.r"
    out.mkdir()
    with pytest.raises(KeyboardInterrupt):
        depth_planner.train_depth_planner(out, profile, seed=3, resume_dir=state_dir)
    monkeypatch.setattr(training, "save_state", recording)
    result = depth_planner.train_depth_planner(out, profile, seed=3, resume_dir=state_dir)
    assert result["kept_chunk"] == 0 and len(steps) == 3
    assert load_learner(out / depth_planner.PLANNER_DIR).steps == steps[0] != steps[-1]


def test_stage_key_follows_the_training_scene(monkeypatch: pytest.MonkeyPatch) -> None:
    import dataclasses

    profile = get_profile("tiny")
    before = depth_planner.stage_key(profile, 0)
    real = depth_planner.generate_scene

    def with_other_friction(*args, **kwargs):
        spec = real(*args, **kwargs)
        return dataclasses.replace(spec, pools=tuple(dataclasses.replace(p, friction=0.5) for p in spec.pools))

    monkeypatch.setattr(depth_planner, "generate_scene", with_other_friction)
    assert depth_planner.stage_key(profile, 0) != before
    assert before["version"] == 3
