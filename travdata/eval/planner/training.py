"""The one chunked, resumable training loop of every planner: Stage 2's depth planner, Stage 4's runs and BC.

Training goes in chunks that end at the learning-curve points (`chunks`). What one chunk does is a
`ChunkSteps`: `OnlineSteps` collects environment steps with `run_online` (the online learners, the depth
planner), `GradientSteps` takes gradient steps on offline batches (BC); both end a chunk with one evaluation
episode, the chunk's curve point. `train_in_chunks` runs the chunks from where a `ResumeState` left off, keeps
the best-evaluated learner when asked (Stage 2), calls `after_chunk` after each point (the Stage-4 runs score
the learner on the test scenes there at budget fractions) and checkpoints the state after every chunk.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np

from travdata.eval.agents import Learner, LoopConfig, MixedSampler, ReplayBuffer, evaluate, run_online
from travdata.eval.agents.loop import EVAL_SEED_BASE
from travdata.eval.planner.state import ResumeState, save_state

SCORE = "eval/return"
"""The learning-curve metric that decides which chunk's learner is the best."""
CHUNK_SEED_STRIDE = 1000
"""An online chunk's loop seed is the run's seed + CHUNK_SEED_STRIDE x the chunk's index."""

Curve = list[dict[str, float]]
"""A learning curve: one dict of `charts/`, `eval/`, `losses/` and `train/` floats per chunk."""
AfterChunk = Callable[[int], Mapping[str, Any]]
"""Called with the number of finished chunks after each chunk's curve point; returns the JSON-ready extra
results to checkpoint with the state."""


def chunks(total: int, points: int) -> list[tuple[int, int]]:
    """(first unit, length) of `points` near-equal chunks of `total` units (fewer when total < points)."""
    size = -(-total // points)
    return [(first, min(size, total - first)) for first in range(0, total, size)]


def chunk_ends(total: int, points: int) -> list[int]:
    """The unit count at the end of each chunk of `chunks(total, points)` (the curve points' x)."""
    return [first + n for first, n in chunks(total, points)]


def best_chunk(curve: Curve) -> int:
    """Index of the curve point with the highest SCORE (the first of equals); -1 for an empty curve."""
    scores = [float(point[SCORE]) for point in curve]
    return max(range(len(scores)), key=lambda i: (scores[i], -i)) if scores else -1


class ChunkSteps(Protocol):
    """What one chunk of training is: `run` trains `n` units and returns the chunk's curve point."""

    online: ReplayBuffer | None
    """The online replay buffer the chunks fill (checkpointed), or None."""

    def run(self, learner: Learner, sampler: MixedSampler, index: int, first: int, n: int) -> dict[str, float]:
        """Chunk `index`: units `first` .. `first + n - 1` of training, then one evaluation."""
        ...

    @property
    def resets(self) -> int:
        """Goal-cycling resets of the training environment so far (checkpointed)."""
        ...

    def restore(self, resets: int) -> None:
        """Continue the training environment's goal cycle after `resets` resets."""
        ...


@dataclass
class OnlineSteps:
    """Chunks of environment steps: each chunk is one `run_online` call that ends in one evaluation episode."""

    env: gym.Env
    """The training environment; its resets walk a goal cycle that a resumed run continues, so it has
    `reset_count` and `set_reset_count(n)` (observation.FlatPlannerEnv)."""
    eval_env: gym.Env
    """The environment of the curve's evaluation episodes."""
    online: ReplayBuffer
    """The buffer the collected transitions go to."""
    start_steps: int
    """Warm-up steps with uniformly random actions and no updates, counted from the run's first step."""
    seed: int
    """The run's seed; chunk i runs with seed + CHUNK_SEED_STRIDE * i."""

    def run(self, learner: Learner, sampler: MixedSampler, index: int, first: int, n: int) -> dict[str, float]:
        """`n` environment steps from step `first` on; the point's `charts/env_steps` is first + n."""
        loop = LoopConfig(
            total_steps=n,
            start_steps=min(n, max(0, self.start_steps - first)),
            eval_every=n,
            eval_episodes=1,
            seed=self.seed + CHUNK_SEED_STRIDE * index,
        )
        point = run_online(self.env, self.eval_env, learner, self.online, sampler, loop)[-1]
        return {**point, "charts/env_steps": float(first + n)}

    @property
    def resets(self) -> int:
        return int(self.env.reset_count)  # type: ignore[attr-defined]

    def restore(self, resets: int) -> None:
        self.env.set_reset_count(resets)  # type: ignore[attr-defined]


@dataclass
class GradientSteps:
    """Chunks of gradient steps on sampled batches (BC): `n` updates, then one evaluation episode.

    No environment steps are taken in training, so the point's `charts/env_steps` is 0 and `charts/updates`
    counts the gradient steps. Every chunk's evaluation episode uses seed EVAL_SEED_BASE + `seed`.
    """

    eval_env: gym.Env
    """The environment of the curve's evaluation episodes."""
    batch_size: int
    """Rows per gradient step."""
    seed: int
    """The run's seed."""
    on_update: Callable[[], None] | None = None
    """Called after every gradient step (progress bars)."""
    online: ReplayBuffer | None = None
    """Always None: offline-only training fills no buffer."""

    def run(self, learner: Learner, sampler: MixedSampler, index: int, first: int, n: int) -> dict[str, float]:
        """`n` gradient steps from step `first` on; the point's `charts/updates` is first + n."""
        metrics: dict[str, float] = {}
        for _ in range(n):
            metrics = learner.update(sampler.sample(self.batch_size))
            if self.on_update is not None:
                self.on_update()
        policy = lambda o: learner.act(o.astype(np.float32), deterministic=True)  # noqa: E731
        result = evaluate(self.eval_env, policy, 1, seed=EVAL_SEED_BASE + self.seed)
        return {"charts/env_steps": 0.0, "charts/updates": float(first + n), **result, **metrics}

    @property
    def resets(self) -> int:
        return 0

    def restore(self, resets: int) -> None:
        return None


def train_in_chunks(
    steps: ChunkSteps,
    learner: Learner,
    sampler: MixedSampler,
    *,
    total: int,
    points: int,
    checkpoint: Path | None = None,
    resume: ResumeState | None = None,
    keep_best: bool = False,
    after_chunk: AfterChunk | None = None,
) -> Curve:
    """Train `learner` for `total` units in `points` chunks, one learning-curve point per chunk; return the curve.

    `resume`: the state a previous call checkpointed (`load_state`); training continues after its last chunk,
    with its curve, its sampler generator and its goal-cycle position. The caller builds `learner` and the
    buffers from it (`resume.learner`, `resume.online`) before making `sampler`, since the sampler draws from
    them. With `checkpoint`, the state is saved there after every chunk. With `keep_best` (needs
    `checkpoint`), the learner of every chunk that evaluates above all earlier ones (SCORE) is kept in the
    checkpoint too (`load_best`). `after_chunk(finished chunks)` runs after each chunk's point and returns
    the extra results to checkpoint with it.
    """
    if keep_best and checkpoint is None:
        raise ValueError("train_in_chunks(keep_best=True) needs a checkpoint folder to keep the best learner in")
    if resume is not None and resume.learner is not learner:
        raise ValueError("train_in_chunks(resume=...) must train the resumed learner (resume.learner)")
    curve: Curve = []
    start = 0
    if resume is not None:
        curve, start = list(resume.curve), resume.chunk
        sampler.set_rng_state(dict(resume.sampler_rng))
        steps.restore(resume.resets)
    for index, (first, n) in enumerate(chunks(total, points)):
        if index < start:
            continue
        curve.append(steps.run(learner, sampler, index, first, n))
        is_best = keep_best and best_chunk(curve) == len(curve) - 1
        extra = after_chunk(index + 1) if after_chunk is not None else {}
        if checkpoint is not None:
            state = ResumeState(
                learner, steps.online, sampler.rng_state(), tuple(curve), index + 1, steps.resets, extra
            )
            save_state(checkpoint, state, learner if is_best else None)
    return curve


__all__ = [
    "CHUNK_SEED_STRIDE",
    "SCORE",
    "AfterChunk",
    "ChunkSteps",
    "Curve",
    "GradientSteps",
    "OnlineSteps",
    "best_chunk",
    "chunk_ends",
    "chunks",
    "train_in_chunks",
]
