"""The planners' chunked training loop: an interrupted run resumes to the uninterrupted result, online (environment
steps) and offline (BC's gradient steps); the best-evaluated chunk's learner is kept; the chunk schedule."""

from __future__ import annotations

import itertools
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch

from travdata.eval.agents import BCConfig, BCLearner, MixedSampler, ReplayBuffer, SACLearner, sac
from travdata.eval.planner import (
    GradientSteps,
    OnlineSteps,
    ResumeState,
    best_chunk,
    chunk_ends,
    chunks,
    load_best,
    load_state,
    train_in_chunks,
    training,
)

STEPS, POINTS, START = 24, 3, 6
"""Online budget of the tests: three chunks of 8 environment steps, the first 6 steps random."""
PROBE = np.linspace(-1.0, 1.0, 12, dtype=np.float32).reshape(4, 3)
"""Pendulum observations the trained policies are compared on."""


class CountedResets(gym.Wrapper):
    """Pendulum whose k-th unseeded reset starts from seed 100 + k, so the start states follow the reset count
    (like the benchmark's goal cycle): a resumed run that lost the count would start other episodes."""

    def __init__(self) -> None:
        super().__init__(gym.make("Pendulum-v1", max_episode_steps=10))
        self._resets = 0

    @property
    def reset_count(self) -> int:
        return self._resets

    def set_reset_count(self, n: int) -> None:
        self._resets = int(n)

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        self._resets += 1
        return self.env.reset(seed=100 + self._resets if seed is None else seed, options=options)


@pytest.fixture(autouse=True)
def _one_thread() -> None:
    torch.set_num_threads(1)


def _crash_after_first_save(monkeypatch: pytest.MonkeyPatch) -> None:
    real = training.save_state

    def crash(*args: Any, **kwargs: Any) -> None:
        real(*args, **kwargs)
        raise KeyboardInterrupt

    monkeypatch.setattr(training, "save_state", crash)


def _online_run(ckpt: Path, resume: ResumeState | None = None, **kwargs: Any) -> tuple[list, SACLearner, CountedResets]:
    """SAC on Pendulum in POINTS chunks of STEPS, checkpointed in `ckpt`, continued from `resume` if given."""
    learner = resume.learner if resume is not None else SACLearner(3, 1, sac(hidden_dims=(16, 16), batch_size=8))
    online = resume.online if resume is not None else ReplayBuffer(3, 1, STEPS)
    env = CountedResets()
    sampler = MixedSampler(None, online, 0.0, seed=0)
    steps = OnlineSteps(env, gym.make("Pendulum-v1", max_episode_steps=10), online, START, seed=0)
    curve = train_in_chunks(
        steps, learner, sampler, total=STEPS, points=POINTS, checkpoint=ckpt, resume=resume, **kwargs
    )
    return curve, learner, env


def _assert_same_policy(a: Any, b: Any) -> None:
    np.testing.assert_array_equal(a.act(PROBE, deterministic=True), b.act(PROBE, deterministic=True))


def _offline_buffer() -> ReplayBuffer:
    rng = np.random.default_rng(0)
    buffer = ReplayBuffer(3, 1, 64)
    obs = rng.standard_normal((64, 3)).astype(np.float32)
    action = np.tanh(obs[:, :1]).astype(np.float32)
    buffer.add_many(obs, action, np.zeros(64, np.float32), obs, np.zeros(64, np.float32))
    return buffer


def _bc_run(ckpt: Path, resume: ResumeState | None = None, **kwargs: Any) -> tuple[list, BCLearner]:
    """BC in POINTS chunks of STEPS gradient steps on a fixed offline buffer, checkpointed in `ckpt`."""
    learner = resume.learner if resume is not None else BCLearner(3, 1, BCConfig(hidden_dims=(16, 16), batch_size=8))
    sampler = MixedSampler(_offline_buffer(), None, 1.0, seed=0)
    steps = GradientSteps(gym.make("Pendulum-v1", max_episode_steps=10), batch_size=8, seed=0)
    curve = train_in_chunks(
        steps, learner, sampler, total=STEPS, points=POINTS, checkpoint=ckpt, resume=resume, **kwargs
    )
    return curve, learner


def test_interrupted_online_training_resumes_to_the_uninterrupted_result(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    whole, learner, env = _online_run(tmp_path / "whole")
    _crash_after_first_save(monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        _online_run(tmp_path / "cut")
    monkeypatch.undo()
    state = load_state(tmp_path / "cut", "cpu")
    assert state is not None and state.chunk == 1 and state.online is not None and len(state.online) == 8
    assert state.resets > 0  # the first chunk started at least one episode
    resumed, resumed_learner, resumed_env = _online_run(tmp_path / "cut", resume=state)
    assert [p["charts/env_steps"] for p in whole] == [8.0, 16.0, 24.0]
    assert resumed == whole
    assert resumed_env.reset_count == env.reset_count
    _assert_same_policy(resumed_learner, learner)


def test_interrupted_bc_training_resumes_to_the_uninterrupted_result(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    whole, learner = _bc_run(tmp_path / "whole")
    _crash_after_first_save(monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        _bc_run(tmp_path / "cut")
    monkeypatch.undo()
    state = load_state(tmp_path / "cut", "cpu")
    assert state is not None and state.chunk == 1 and state.online is None and state.resets == 0
    resumed, resumed_learner = _bc_run(tmp_path / "cut", resume=state)
    assert [(p["charts/env_steps"], p["charts/updates"]) for p in whole] == [(0.0, 8.0), (0.0, 16.0), (0.0, 24.0)]
    assert all(np.isfinite(p["losses/bc"]) for p in whole)
    assert resumed == whole
    _assert_same_policy(resumed_learner, learner)


class ScriptedScores:
    """Chunk steps that train BC for real but report `scores` as the chunks' evaluation returns."""

    online = None
    resets = 0

    def __init__(self, scores: list[float]) -> None:
        self.scores = scores
        self.updates_at_point: list[int] = []

    def run(self, learner: Any, sampler: Any, index: int, first: int, n: int) -> dict[str, float]:
        for _ in range(n):
            learner.update(sampler.sample(8))
        self.updates_at_point.append(learner.steps)
        return {"charts/updates": float(first + n), "eval/return": self.scores[index]}

    def restore(self, resets: int) -> None:
        return None


@pytest.mark.parametrize("scores", [[1.0, 5.0, 2.0], [5.0, 5.0, 2.0], [1.0, 2.0, 3.0]])
def test_the_best_evaluated_chunk_is_kept_first_of_equals(tmp_path: Path, scores: list[float]) -> None:
    steps = ScriptedScores(scores)
    learner = BCLearner(3, 1, BCConfig(hidden_dims=(8,), batch_size=8))
    sampler = MixedSampler(_offline_buffer(), None, 1.0, seed=0)
    curve = train_in_chunks(
        steps, learner, sampler, total=STEPS, points=POINTS, checkpoint=tmp_path / "s", keep_best=True
    )
    kept = best_chunk(curve)
    assert kept == scores.index(max(scores))
    best = load_best(tmp_path / "s", "cpu")
    assert best is not None and best.steps == steps.updates_at_point[kept]


def test_after_chunk_results_are_checkpointed_with_each_chunk(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    seen: list[int] = []

    def after_chunk(finished: int) -> dict[str, Any]:
        seen.append(finished)
        return {"finished": list(seen)}

    _crash_after_first_save(monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        _bc_run(tmp_path / "s", after_chunk=after_chunk)
    monkeypatch.undo()
    state = load_state(tmp_path / "s", "cpu")
    assert state is not None and dict(state.extra) == {"finished": [1]}
    _bc_run(tmp_path / "s", resume=state, after_chunk=after_chunk)
    assert seen == [1, 2, 3]  # chunk 1 is not run (nor scored) again


def test_keep_best_needs_a_checkpoint() -> None:
    with pytest.raises(ValueError, match="checkpoint"):
        train_in_chunks(ScriptedScores([0.0]), None, None, total=1, points=1, keep_best=True)  # type: ignore[arg-type]


def test_a_resume_must_train_the_resumed_learner(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    _crash_after_first_save(monkeypatch)
    with pytest.raises(KeyboardInterrupt):
        _bc_run(tmp_path / "s")
    monkeypatch.undo()
    state = load_state(tmp_path / "s", "cpu")
    assert state is not None
    other = BCLearner(3, 1, BCConfig(hidden_dims=(16, 16), batch_size=8))
    sampler = MixedSampler(_offline_buffer(), None, 1.0, seed=0)
    with pytest.raises(ValueError, match="resumed learner"):
        train_in_chunks(ScriptedScores([0.0] * 3), other, sampler, total=STEPS, points=POINTS, resume=state)


@pytest.mark.parametrize(("total", "points"), [(24, 3), (25, 3), (9, 4), (2, 3), (1, 1)])
def test_chunks_tile_the_budget_in_order(total: int, points: int) -> None:
    parts = chunks(total, points)
    assert parts[0][0] == 0 and all(n >= 1 for _, n in parts) and len(parts) <= points
    assert all(a + n == b for (a, n), (b, _) in itertools.pairwise(parts))
    assert chunk_ends(total, points) == [a + n for a, n in parts] and chunk_ends(total, points)[-1] == total
    assert max(n for _, n in parts) - min(n for _, n in parts[:-1] or parts) == 0  # equal but the last
