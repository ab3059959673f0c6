"""Learners sharing one core: RLPD, vanilla SAC, SAC + BC and BC, with their buffers and networks.

What the planner observes and the offline transitions it learns from live in travdata.eval.planner.
"""

from travdata.errors import CheckpointError
from travdata.eval.agents.bc_learner import BCLearner
from travdata.eval.agents.buffers import Batch, MixedSampler, ReplayBuffer
from travdata.eval.agents.config import BCConfig, SACConfig, rlpd, rlpd_droq, sac, sac_bc
from travdata.eval.agents.loop import LoopConfig, evaluate, run_online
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
    "ReplayBuffer",
    "SACConfig",
    "SACLearner",
    "evaluate",
    "load_learner",
    "make_learner",
    "rlpd",
    "rlpd_droq",
    "run_online",
    "sac",
    "sac_bc",
]
