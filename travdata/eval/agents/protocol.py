"""The learner protocol every method implements, and constructors that pick the class from a config."""

from __future__ import annotations

from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from travdata.errors import CheckpointError
from travdata.eval.agents.bc_learner import BCLearner
from travdata.eval.agents.buffers import Batch
from travdata.eval.agents.checkpoint import load_checkpoint
from travdata.eval.agents.config import BCConfig, SACConfig
from travdata.eval.agents.sac_learner import SACLearner


@runtime_checkable
class Learner(Protocol):
    """What the benchmark needs from a method: train on batches, act, save; metrics as prefixed floats."""

    @property
    def batch_rows(self) -> int:
        """Rows one `update` consumes (batch size x UTD ratio)."""
        ...

    @property
    def minibatches(self) -> int:
        """How many equal minibatches a batch of `batch_rows` holds (the UTD ratio; 1 for BC)."""
        ...

    def update(self, batch: Batch) -> dict[str, float]:
        """One learner step; metric names start with `losses/` or `train/`."""
        ...

    def act(self, obs: np.ndarray, deterministic: bool = False) -> np.ndarray:
        """Actions in [-1, 1] for one observation (obs_dim,) or a stack (N, obs_dim)."""
        ...

    def save(self, path: Path) -> None:
        """Write a checkpoint directory that `load_learner` restores exactly."""
        ...


def make_learner(
    config: SACConfig | BCConfig,
    obs_dim: int,
    action_dim: int,
    device: str = "cpu",
    compile_networks: bool = False,
) -> Learner:
    """A fresh learner for `config`: BCLearner for BCConfig, SACLearner (RLPD/SAC/SAC+BC) for SACConfig.

    `compile_networks` applies to the SAC family only (see SACLearner); BC is cheap enough without it.
    """
    if isinstance(config, BCConfig):
        return BCLearner(obs_dim, action_dim, config, device)
    return SACLearner(obs_dim, action_dim, config, device, compile_networks=compile_networks)


def load_learner(path: Path, device: str = "cpu") -> Learner:
    """Load any learner checkpoint written by `Learner.save`."""
    _, state = load_checkpoint(path)
    kinds: dict[str, type[SACLearner] | type[BCLearner]] = {"SACLearner": SACLearner, "BCLearner": BCLearner}
    kind = state.get("learner")
    if kind not in kinds:
        raise CheckpointError(f"{path}: unknown learner kind {kind!r}; expected one of {sorted(kinds)}")
    return kinds[kind].load(path, device)


__all__ = ["Learner", "load_learner", "make_learner"]
