"""The resumable state of a chunked training run, written after every learning-curve chunk.

After each chunk the learner (with its optimiser moments and random generator), the online replay buffer,
the sampler's generator, the learning curve so far, the environment's goal-cycle position and the caller's
extra results are written into one folder (a temporary sibling, then renamed), so a run interrupted at any
time continues from its last finished chunk and ends bit for bit where an uninterrupted run would. A run
that keeps its best-evaluated learner (Stage 2) also carries that learner, so a resumed run keeps the same one.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from travdata.eval.agents import Learner, ReplayBuffer, load_learner

STATE_FILE = "state.json"
"""Counters, curve, sampler generator and extra results inside a state folder (learner and buffer beside it)."""
LEARNER_DIR = "learner"
"""The learner after the last finished chunk, inside a state folder."""
ONLINE_FILE = "online.safetensors"
"""The online replay buffer inside a state folder (absent for offline-only runs)."""
BEST_LEARNER_DIR = "best_learner"
"""The best-evaluated learner so far inside a state folder (only for runs that keep their best)."""


@dataclass(frozen=True)
class ResumeState:
    """Everything a chunked run needs to continue after `chunk` finished chunks."""

    learner: Learner
    """The learner after the last finished chunk."""
    online: ReplayBuffer | None
    """The online replay buffer (None for runs that train on offline data only, such as BC)."""
    sampler_rng: Mapping[str, Any]
    """The batch sampler's generator state (`MixedSampler.rng_state()`)."""
    curve: tuple[dict[str, float], ...]
    """The learning-curve points so far, one per finished chunk."""
    chunk: int
    """Finished chunks."""
    resets: int = 0
    """Goal-cycling resets of the training environment so far (0 where no environment steps are taken)."""
    extra: Mapping[str, Any] = field(default_factory=dict)
    """JSON-ready results of the run so far that are not on the curve (the Stage-4 budget evaluations)."""

    def __post_init__(self) -> None:
        if self.chunk != len(self.curve):
            raise ValueError(f"ResumeState after {self.chunk} chunks holds {len(self.curve)} curve points")


def save_state(ckpt: Path, state: ResumeState, best: Learner | None = None) -> None:
    """Write `state` into the folder `ckpt` (a temporary sibling first, then renamed over it).

    `best`: a learner to keep as the best-evaluated one; None carries over the one `ckpt` holds (if any).
    """
    ckpt = Path(ckpt)
    tmp = ckpt.with_name(ckpt.name + ".tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir(parents=True)
    state.learner.save(tmp / LEARNER_DIR)
    if best is not None:
        best.save(tmp / BEST_LEARNER_DIR)
    elif (ckpt / BEST_LEARNER_DIR).exists():
        shutil.copytree(ckpt / BEST_LEARNER_DIR, tmp / BEST_LEARNER_DIR)
    if state.online is not None:
        state.online.save(tmp / ONLINE_FILE)
    counters = {
        "chunk": state.chunk,
        "curve": list(state.curve),
        "sampler_rng": dict(state.sampler_rng),
        "resets": state.resets,
        "extra": dict(state.extra),
    }
    (tmp / STATE_FILE).write_text(json.dumps(counters))
    shutil.rmtree(ckpt, ignore_errors=True)
    tmp.rename(ckpt)


def load_state(ckpt: Path, device: str) -> ResumeState | None:
    """The state `save_state` wrote into `ckpt`, learner on `device`; None when `ckpt` holds none."""
    ckpt = Path(ckpt)
    if not (ckpt / STATE_FILE).exists():
        return None
    counters = json.loads((ckpt / STATE_FILE).read_text())
    online = ckpt / ONLINE_FILE
    return ResumeState(
        learner=load_learner(ckpt / LEARNER_DIR, device),
        online=ReplayBuffer.load(online) if online.exists() else None,
        sampler_rng=counters["sampler_rng"],
        curve=tuple(counters["curve"]),
        chunk=int(counters["chunk"]),
        resets=int(counters["resets"]),
        extra=counters["extra"],
    )


def load_best(ckpt: Path, device: str) -> Learner | None:
    """The best-evaluated learner that `save_state(..., best=...)` kept in `ckpt`; None if it holds none."""
    folder = Path(ckpt) / BEST_LEARNER_DIR
    return load_learner(folder, device) if folder.exists() else None


__all__ = ["BEST_LEARNER_DIR", "STATE_FILE", "ResumeState", "load_best", "load_state", "save_state"]
