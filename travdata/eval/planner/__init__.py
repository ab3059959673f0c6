"""The planner stack every study trains on: its observation layout, history stacks, offline transitions, the
embedding pass, one chunked, resumable training loop and its checkpointed state."""

from travdata.eval.planner.embeddings import DatasetEmbeddings, embed_dataset
from travdata.eval.planner.history import history_embeddings
from travdata.eval.planner.observation import (
    PLANNER_STATE_DIM,
    FarAsMax,
    FlatPlannerEnv,
    PlannerActionBounds,
    far_as_max,
    flatten_observation,
)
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
from travdata.eval.planner.transitions import (
    PLANNER_FEATURES,
    PlannerColumns,
    build_transitions,
    goal_in_body_frame,
    offline_buffer,
    read_planner_columns,
)

__all__ = [
    "BEST_LEARNER_DIR",
    "CHUNK_SEED_STRIDE",
    "PLANNER_FEATURES",
    "PLANNER_STATE_DIM",
    "SCORE",
    "STATE_FILE",
    "AfterChunk",
    "ChunkSteps",
    "Curve",
    "DatasetEmbeddings",
    "FarAsMax",
    "FlatPlannerEnv",
    "GradientSteps",
    "OnlineSteps",
    "PlannerActionBounds",
    "PlannerColumns",
    "ResumeState",
    "best_chunk",
    "build_transitions",
    "chunk_ends",
    "chunks",
    "embed_dataset",
    "far_as_max",
    "flatten_observation",
    "goal_in_body_frame",
    "history_embeddings",
    "load_best",
    "load_state",
    "offline_buffer",
    "read_planner_columns",
    "save_state",
    "train_in_chunks",
]
