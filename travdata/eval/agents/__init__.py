"""Learners sharing one core: RLPD, vanilla SAC, SAC + BC and BC, with their buffers and networks."""

from travdata.eval.agents.bc_learner import BCLearner
from travdata.eval.agents.buffers import Batch, MixedSampler, ReplayBuffer
from travdata.eval.agents.config import BCConfig, SACConfig, rlpd, rlpd_droq, sac, sac_bc
from travdata.eval.agents.errors import CheckpointError
from travdata.eval.agents.loop import LoopConfig, evaluate, run_online
from travdata.eval.agents.offline import (
    PlannerActionBounds,
    PlannerColumns,
    build_transitions,
    flatten_planner_obs,
    history_embeddings,
    offline_buffer,
    read_planner_columns,
)
from travdata.eval.agents.protocol import Learner, load_learner, make_learner
from travdata.eval.agents.sac_learner import SACLearner

__all__ = [
    "BCConfig",
    "BCLearner",
    "Batch",
    "CheckpointError",
    "Learner",
    "LoopConfig",
    "MixedSampler",
    "PlannerActionBounds",
    "PlannerColumns",
    "ReplayBuffer",
    "SACConfig",
    "SACLearner",
    "build_transitions",
    "evaluate",
    "flatten_planner_obs",
    "history_embeddings",
    "load_learner",
    "make_learner",
    "offline_buffer",
    "read_planner_columns",
    "rlpd",
    "rlpd_droq",
    "run_online",
    "sac",
    "sac_bc",
]
