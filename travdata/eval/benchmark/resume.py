"""Resumable state of a chunked online training run (Stage 2's depth planner and every Stage-4 run).

Training goes in chunks that end at the learning-curve points. After each chunk the learner (with its
optimiser moments and random generator), the online replay buffer, the sampler's generator, the learning
curve so far and the environment's goal-cycle position are written here, so a run interrupted at any time
continues from its last finished chunk and ends bit for bit where an uninterrupted run would.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

STATE_FILE = "state.json"
"""Counters, curve and sampler generator inside a resume folder (the learner and buffer sit beside it)."""


def save_state(ckpt: Path, learner: Any, online: Any, sampler: Any, curve: list, chunk: int, resets: int) -> None:
    """Write the state after `chunk` finished chunks into `ckpt` (temporary folder, then rename)."""
    ckpt = Path(ckpt)
    tmp = ckpt.with_name(ckpt.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    learner.save(tmp / "learner")
    if online is not None:
        online.save(tmp / "online.safetensors")
    state = {"chunk": chunk, "curve": curve, "sampler_rng": sampler.rng_state(), "resets": resets}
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
) -> list[dict[str, float]]:
    """Online training from chunk `start_chunk` on, one learning-curve point per chunk (appended to `curve`).

    Each chunk is one `run_online` call ending in an evaluation; the warm-up (`start_steps`) counts from the
    first chunk. With `checkpoint`, the state is saved after every chunk so a later call can resume there.
    """
    from travdata.eval.agents import LoopConfig, run_online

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
        if checkpoint is not None:
            save_state(checkpoint, learner, online, sampler, curve, i + 1, env.reset_count)
    return curve


def chunks(total: int, points: int) -> list[tuple[int, int]]:
    """(first step, length) of `points` near-equal chunks of `total` steps (fewer when total < points)."""
    size = -(-total // points)
    return [(first, min(size, total - first)) for first in range(0, total, size)]


__all__ = ["chunks", "load_state", "save_state", "train_in_chunks"]
