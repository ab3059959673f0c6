"""Resumable state of a chunked online training run (Stage 2's depth planner and every Stage-4 run).

Training goes in chunks that end at the learning-curve points. After each chunk the learner (with its
optimiser moments and random generator), the online replay buffer, the sampler's generator, the learning
curve so far and the environment's goal-cycle position are written here, so a run interrupted at any time
continues from its last finished chunk and ends bit for bit where an uninterrupted run would. A run that keeps
its best-evaluated learner (Stage 2) also carries that learner in the state, so a resumed run keeps the same one.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

STATE_FILE = "state.json"
"""Counters, curve and sampler generator inside a resume folder (the learner and buffer sit beside it)."""
BEST_LEARNER_DIR = "best_learner"
"""The best-evaluated learner so far inside a resume folder (only for runs that keep their best)."""
SCORE = "eval/return"
"""The learning-curve metric that decides which chunk's learner is the best."""


def save_state(
    ckpt: Path,
    learner: Any,
    online: Any,
    sampler: Any,
    curve: list,
    chunk: int,
    resets: int,
    best: Any | None = None,
    extra: dict[str, Any] | None = None,
) -> None:
    """Write the state after `chunk` finished chunks into `ckpt` (temporary folder, then rename).

    `best`: a learner to keep as the best-evaluated one; None carries over the one `ckpt` holds (if any).
    `extra`: JSON-ready results of the run so far that are not on the curve (the budget evaluations).
    """
    ckpt = Path(ckpt)
    tmp = ckpt.with_name(ckpt.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    learner.save(tmp / "learner")
    if best is not None:
        best.save(tmp / BEST_LEARNER_DIR)
    elif (ckpt / BEST_LEARNER_DIR).exists():
        shutil.copytree(ckpt / BEST_LEARNER_DIR, tmp / BEST_LEARNER_DIR)
    if online is not None:
        online.save(tmp / "online.safetensors")
    state = {
        "chunk": chunk,
        "curve": curve,
        "sampler_rng": sampler.rng_state(),
        "resets": resets,
        "extra": extra or {},
    }
    (tmp / STATE_FILE).write_text(json.dumps(state))
    shutil.rmtree(ckpt, ignore_errors=True)
    tmp.rename(ckpt)


def load_state(ckpt: Path, device: str) -> dict[str, Any] | None:
    """The state `save_state` wrote, with the learner and online buffer loaded; None when there is none."""
    ckpt = Path(ckpt)
    if not (ckpt / STATE_FILE).exists():
        return None
    from travdata.eval.agents import ReplayBuffer, load_learner

    state = json.loads((ckpt / STATE_FILE).read_text())
    state["learner"] = load_learner(ckpt / "learner", device)
    online = ckpt / "online.safetensors"
    state["online"] = ReplayBuffer.load(online) if online.exists() else None
    return state


def load_best(ckpt: Path, device: str) -> Any | None:
    """The best-evaluated learner kept in `ckpt` by `train_in_chunks(..., keep_best=True)`; None if none."""
    from travdata.eval.agents import load_learner

    folder = Path(ckpt) / BEST_LEARNER_DIR
    return load_learner(folder, device) if folder.exists() else None


def best_chunk(curve: list[dict[str, float]]) -> int:
    """Index of the curve point with the highest SCORE (the first of equals); -1 for an empty curve."""
    scores = [float(point[SCORE]) for point in curve]
    return max(range(len(scores)), key=lambda i: (scores[i], -i)) if scores else -1


def train_in_chunks(
    env: Any,
    eval_env: Any,
    learner: Any,
    online: Any,
    sampler: Any,
    *,
    total_steps: int,
    start_steps: int,
    points: int,
    seed: int,
    curve: list[dict[str, float]],
    start_chunk: int = 0,
    checkpoint: Path | None = None,
    keep_best: bool = False,
    after_chunk: Callable[[int], dict[str, Any]] | None = None,
) -> list[dict[str, float]]:
    """Online training from chunk `start_chunk` on, one learning-curve point per chunk (appended to `curve`).

    Each chunk is one `run_online` call ending in an evaluation; the warm-up (`start_steps`) counts from the
    first chunk. With `checkpoint`, the state is saved after every chunk so a later call can resume there.
    With `keep_best` (needs `checkpoint`), the learner of every chunk that evaluates above all earlier ones
    (SCORE) is kept in the checkpoint too; `load_best` returns it. `after_chunk(finished chunks)` runs after each
    chunk's curve point (the Stage-4 runs score the learner on the test scenes there at budget fractions) and
    returns the JSON-ready extra state to checkpoint with it.
    """
    from travdata.eval.agents import LoopConfig, run_online

    if keep_best and checkpoint is None:
        raise ValueError("train_in_chunks(keep_best=True) needs a checkpoint folder to keep the best learner in")
    for i, (first, n) in enumerate(chunks(total_steps, points)):
        if i < start_chunk:
            continue
        loop = LoopConfig(
            total_steps=n,
            start_steps=min(n, max(0, start_steps - first)),
            eval_every=n,
            eval_episodes=1,
            seed=seed + 1000 * i,
        )
        point = run_online(env, eval_env, learner, online, sampler, loop)[-1]
        curve.append({**point, "charts/env_steps": float(first + n)})
        is_best = keep_best and best_chunk(curve) == len(curve) - 1
        extra = after_chunk(i + 1) if after_chunk is not None else None
        if checkpoint is not None:
            best = learner if is_best else None
            save_state(checkpoint, learner, online, sampler, curve, i + 1, env.reset_count, best, extra)
    return curve


def chunks(total: int, points: int) -> list[tuple[int, int]]:
    """(first step, length) of `points` near-equal chunks of `total` steps (fewer when total < points)."""
    size = -(-total // points)
    return [(first, min(size, total - first)) for first in range(0, total, size)]


__all__ = [
    "BEST_LEARNER_DIR",
    "SCORE",
    "best_chunk",
    "chunks",
    "load_best",
    "load_state",
    "save_state",
    "train_in_chunks",
]
