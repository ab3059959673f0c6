"""The planner stack every study trains on: one chunked, resumable training loop and its checkpointed state."""

from travdata.eval.planner.state import BEST_LEARNER_DIR, STATE_FILE, ResumeState, load_best, load_state, save_state
from travdata.eval.planner.training import (
    CHUNK_SEED_STRIDE,
    SCORE,
    AfterChunk,
    ChunkSteps,
    Curve,
    GradientSteps,
    OnlineSteps,
    best_chunk,
    chunk_ends,
    chunks,
    train_in_chunks,
)

__all__ = [
    "BEST_LEARNER_DIR",
    "CHUNK_SEED_STRIDE",
    "SCORE",
    "STATE_FILE",
    "AfterChunk",
    "ChunkSteps",
    "Curve",
    "GradientSteps",
    "OnlineSteps",
    "ResumeState",
    "best_chunk",
    "chunk_ends",
    "chunks",
    "load_best",
    "load_state",
    "save_state",
    "train_in_chunks",
]
