"""Behaviour cloning: the SAC actor's mode regressed onto demonstrated actions (offline pairs only)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from travdata.eval.agents.buffers import Batch
from travdata.eval.agents.checkpoint import (
    checked_config,
    load_checkpoint,
    load_module,
    load_optimizer,
    optimizer_tensors,
    reading,
    save_checkpoint,
)
from travdata.eval.agents.config import BCConfig, config_to_dict
from travdata.eval.agents.memory import keep_freed_memory
from travdata.eval.agents.networks import TanhGaussianActor
from travdata.eval.agents.optim import adam


class BCLearner:
    """Minimises mean squared error between tanh(mean) of the actor and the batch's actions.

    Uses only (obs, action) of each row; rewards and next observations are ignored. Sharing the actor class
    with SAC means a BC policy is evaluated by the same `act` path as every other learner.
    """

    def __init__(self, obs_dim: int, action_dim: int, config: BCConfig, device: str = "cpu") -> None:
        keep_freed_memory()
        self.obs_dim, self.action_dim, self.config, self.device = obs_dim, action_dim, config, device
        self.generator = torch.Generator(device=device).manual_seed(config.seed)
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(config.seed)
            self.actor = TanhGaussianActor(obs_dim, action_dim, config.hidden_dims).to(device)
        self.actor_opt = adam(self.actor.parameters(), config.lr, device)
        self.steps = 0

    @property
    def minibatches(self) -> int:
        """Minibatches per `update` batch (the UTD ratio)."""
        return 1

    @property
    def batch_rows(self) -> int:
        """Rows `update` expects."""
        return self.config.batch_size

    def update(self, batch: Batch) -> dict[str, float]:
        """One Adam step on the batch's (obs, action) pairs; returns {'losses/bc': mse}."""
        loss = (self.actor.mode(batch.obs) - batch.action).pow(2).mean()
        self.actor_opt.zero_grad()
        loss.backward()
        self.actor_opt.step()
        self.steps += 1
        return {"losses/bc": float(loss.detach())}

    @torch.inference_mode()
    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        """The cloned action in [-1, 1] for obs (obs_dim,) or (N, obs_dim); BC always acts by its mode."""
        x = torch.as_tensor(np.asarray(obs, np.float32), device=self.device)
        single = x.dim() == 1
        out = self.actor.mode(x[None] if single else x).cpu().numpy()
        return out[0] if single else out

    def save(self, path: Path) -> None:
        """Write a checkpoint directory (safetensors + JSON)."""
        tensors = {f"actor.{k}": v for k, v in self.actor.state_dict().items()}
        opt_tensors, groups = optimizer_tensors(self.actor_opt, "actor_opt")
        tensors |= opt_tensors
        tensors["generator"] = self.generator.get_state()
        state = {
            "learner": "BCLearner",
            "config": config_to_dict(self.config),
            "obs_dim": self.obs_dim,
            "action_dim": self.action_dim,
            "steps": self.steps,
            "optimizers": {"actor_opt": groups},
        }
        save_checkpoint(path, tensors, state)

    @classmethod
    def load(cls, path: Path, device: str = "cpu") -> BCLearner:
        """Rebuild a learner from `save`'s directory."""
        tensors, state = load_checkpoint(path)
        with reading(Path(path)):
            config = checked_config(Path(path), state, "BCLearner", BCConfig)
            learner = cls(int(state["obs_dim"]), int(state["action_dim"]), config, device)
            load_module(learner.actor, tensors, "actor", Path(path))
            load_optimizer(learner.actor_opt, tensors, "actor_opt", state["optimizers"]["actor_opt"])
            learner.generator.set_state(tensors["generator"])
            learner.steps = int(state["steps"])
        return learner


__all__ = ["BCLearner"]
