"""Stage 2 (the depth planner) resumes from its last learning-curve chunk and ends where an uninterrupted run does."""

from __future__ import annotations

from pathlib import Path

import pytest

from travdata.eval.benchmark import depth_planner, resume
from travdata.eval.benchmark.profile import get_profile

pytestmark = pytest.mark.slow


def test_interrupted_depth_planner_resumes_to_the_uninterrupted_result(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    profile = get_profile("tiny").with_overrides(depth_steps=24, depth_start_steps=8, curve_points=2)
    (tmp_path / "whole").mkdir()
    whole = depth_planner.train_depth_planner(tmp_path / "whole", profile, seed=3, resume_dir=tmp_path / "whole.r")

    real = resume.save_state

    def crash_after_first(*args, **kwargs) -> None:
        real(*args, **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(resume, "save_state", crash_after_first)
    out, state_dir = tmp_path / "resumed", tmp_path / "resumed.r"
    out.mkdir()
    with pytest.raises(KeyboardInterrupt):
        depth_planner.train_depth_planner(out, profile, seed=3, resume_dir=state_dir)
    saved = resume.load_state(state_dir, "cpu")
    assert saved is not None and saved["chunk"] == 1 and len(saved["online"]) == 12
    monkeypatch.setattr(resume, "save_state", real)
    steps = []
    resumed = depth_planner.train_depth_planner(
        out, profile, seed=3, on_step=lambda: steps.append(1), resume_dir=state_dir
    )
    assert len(resumed["curve"]) == 2
    assert resumed["curve"] == whole["curve"]
    assert resumed["depth_encoder_digest"] == whole["depth_encoder_digest"]
    assert len(steps) == 24  # 12 replayed for the progress bar on resume, 12 trained
