"""The SAC-family learner: RLPD, vanilla SAC and SAC + BC are one update rule with config switches.

Per `update(batch)`: `utd_ratio` critic steps (each on its own minibatch; TD target = min over a random
subset of `num_min_qs` target critics, only those evaluated), a Polyak update of the targets after each,
then one actor step and one temperature step on the last minibatch. The actor maximises the ensemble mean
Q (RLPD); with `bc_weight > 0` its loss is rescaled by bc_weight / mean|Q| and an MSE to the offline actions
is added (TD3+BC's normalisation).

Every variant runs the same fused path: the Gaussian noise of all UTD steps and their target subsets are
drawn in one call before the loop (`draw_noise`), Adam is PyTorch's fused kernel, the targets are averaged
in place over all parameters at once, and metrics stay tensors until one host transfer at the end.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from travdata.errors import CheckpointError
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
from travdata.eval.agents.config import SACConfig, config_to_dict
from travdata.eval.agents.memory import keep_freed_memory
from travdata.eval.agents.networks import EnsembleCritic, TanhGaussianActor, Temperature
from travdata.eval.agents.optim import adam, flatten_parameters, lerp_flat_
from travdata.eval.encoders import ImageStateEncoder


@dataclass(frozen=True)
class UpdateNoise:
    """The random draws of one `update` call except dropout masks, made in one go before the loop."""

    next_eps: torch.Tensor
    """(utd_ratio, B, action_dim) standard normal noise of the next-action samples in the TD targets."""
    actor_eps: torch.Tensor
    """(B, action_dim) noise of the actor step's action samples."""
    target_members: torch.Tensor | None
    """(utd_ratio, num_min_qs) int64 target critics per critic step; None when all of them are used."""


class SACLearner:
    """RLPD / SAC / SAC + BC on flat observations (B, obs_dim) and actions in [-1, 1]^action_dim."""

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        config: SACConfig,
        device: str = "cpu",
        compile_networks: bool = False,
        encoder: nn.Module | None = None,
    ) -> None:
        """Build networks and optimisers from `config`.

        `encoder` (e.g. travdata.eval.encoders.ImageStateEncoder, with `out_dim` and `describe()`) maps raw
        observations to the features the actor and critics see; it is trained by the critic loss only and
        saved with the checkpoint. Without it, observations are used as they are (frozen embeddings).

        `compile_networks` wraps the critic, target critic and actor trunk in torch.compile. Measured on
        CPU at the paper's sizes (bench/agents.py, one pinned core) on the fused path: no faster for RLPD's
        10 critics (0.95x the critic steps per CPU second) after 1-3 minutes of compiling, so it is off
        by default; it is kept for GPUs, where it is unmeasured here. Results match eager mode up to
        floating-point rounding.
        """
        keep_freed_memory()
        self.obs_dim, self.action_dim, self.config, self.device = obs_dim, action_dim, config, device
        self.generator = torch.Generator(device=device).manual_seed(config.seed)
        self.encoder = encoder.to(device) if encoder is not None else None
        feat_dim = int(encoder.out_dim) if encoder is not None else obs_dim
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(config.seed)
            self.actor = TanhGaussianActor(feat_dim, action_dim, config.hidden_dims).to(device)
            self.critic = EnsembleCritic(
                feat_dim,
                action_dim,
                config.hidden_dims,
                config.num_qs,
                layer_norm=config.critic_layer_norm,
                dropout=config.critic_dropout,
            ).to(device)
        self.target_critic = copy.deepcopy(self.critic).requires_grad_(False)
        self.temperature = Temperature(config.init_temperature).to(device)
        self.target_entropy = -config.target_entropy_scale * action_dim
        self.actor_opt = adam(self.actor.parameters(), config.actor_lr, device)
        critic_params = [*self.critic.parameters(), *(encoder.parameters() if encoder is not None else [])]
        self.critic_opt = adam(critic_params, config.critic_lr, device)
        # the critic's parameters come first in critic_opt's buffer; the targets get a buffer of their own,
        # so the Polyak update is one lerp over both
        n_critic = sum(p.numel() for p in self.critic.parameters())
        self._online_flat = self.critic_opt.flat[:n_critic]
        self._target_flat = flatten_parameters(list(self.target_critic.parameters()))
        self.temperature_opt = adam(self.temperature.parameters(), config.temperature_lr, device)
        self.steps = 0
        if compile_networks:
            self.critic.forward = torch.compile(self.critic.forward, dynamic=False)
            self.target_critic.forward = torch.compile(self.target_critic.forward, dynamic=False)
            self.actor.net.forward = torch.compile(self.actor.net.forward, dynamic=False)

    def _modules(self) -> tuple[str, ...]:
        names = ("actor", "critic", "target_critic", "temperature")
        return names if self.encoder is None else (*names, "encoder")

    @property
    def minibatches(self) -> int:
        """Minibatches per `update` batch (the UTD ratio)."""
        return self.config.utd_ratio

    @property
    def batch_rows(self) -> int:
        """Rows `update` expects: utd_ratio minibatches of batch_size."""
        return self.config.batch_size * self.config.utd_ratio

    def _features(self, obs: torch.Tensor) -> torch.Tensor:
        return obs if self.encoder is None else self.encoder(obs)

    def draw_noise(self) -> UpdateNoise:
        """The Gaussian noise and target subsets of one `update` call, from the learner's generator."""
        cfg, gen = self.config, self.generator
        utd, b, a = cfg.utd_ratio, cfg.batch_size, self.action_dim
        eps = torch.randn((utd + 1, b, a), generator=gen, device=self.device)
        members = None
        if cfg.num_min_qs < cfg.num_qs:
            draws = torch.rand((utd, cfg.num_qs), generator=gen, device=self.device)
            members = draws.argsort(dim=1)[:, : cfg.num_min_qs]  # a uniform k-subset per step
        return UpdateNoise(next_eps=eps[:utd], actor_eps=eps[utd], target_members=members)

    def _critic_step(self, mb: Batch, eps: torch.Tensor, members: torch.Tensor | None, alpha: torch.Tensor):
        cfg = self.config
        with torch.no_grad():
            next_feat = self._features(mb.next_obs)
            next_action, next_logp, _ = self.actor.sample_and_mode(next_feat, eps=eps)
            next_q = self.target_critic(next_feat, next_action, members, self.generator).amin(dim=0)
            if cfg.backup_entropy:
                next_q = next_q.sub_(alpha * next_logp)
            target = torch.addcmul(mb.reward, (1.0 - mb.done).mul_(cfg.gamma), next_q)
        q = self.critic(self._features(mb.obs), mb.action, None, self.generator)
        with torch.no_grad():
            # loss = mean((q - target)^2) over members and rows; its gradient 2 (q - target) / n is passed
            # to backward directly instead of recording three more graph nodes
            err = q.detach() - target
            loss = err.square().mean()
            grad_q = err.mul_(2.0 / err.numel())
        self.critic_opt.zero_grad()
        q.backward(grad_q)
        self.critic_opt.step()
        with torch.no_grad():
            lerp_flat_(self._target_flat, self._online_flat, cfg.tau)
        return loss.detach(), q.detach().mean()

    def _actor_step(self, mb: Batch, eps: torch.Tensor, alpha: torch.Tensor) -> dict[str, torch.Tensor]:
        cfg = self.config
        with torch.no_grad():
            feat = self._features(mb.obs)  # the actor does not train the encoder (DrQ convention)
        self.critic.requires_grad_(False)
        try:
            action, logp, mode = self.actor.sample_and_mode(feat, eps=eps)
            q = self.critic(feat, action, None, self.generator).mean(dim=0)
            loss = (alpha * logp - q).mean()
            metrics = {"losses/actor": loss.detach(), "train/entropy": -logp.detach().mean()}
            if cfg.bc_weight > 0.0:
                scale = cfg.bc_weight / q.abs().mean().detach().clamp(min=1e-6)
                err = (mode - mb.action).pow(2).mean(dim=-1)
                bc = (err * mb.offline).sum() / mb.offline.sum().clamp(min=1.0)
                loss = scale * loss + bc
                metrics["losses/bc"] = bc.detach()
            self.actor_opt.zero_grad()
            loss.backward()
            self.actor_opt.step()
        finally:
            self.critic.requires_grad_(True)
        with torch.no_grad():
            # loss = alpha * mean(-logp - target entropy) with alpha = exp(log_alpha), so its gradient is
            # the loss itself: written out instead of an autograd graph of one scalar
            temp_loss = alpha * (metrics["train/entropy"] - self.target_entropy)
            self.temperature_opt.grad.copy_(temp_loss)
            self.temperature_opt.step()
            metrics["losses/temperature"] = temp_loss
            metrics["train/alpha"] = self.temperature()
        return metrics

    def apply_update(self, batch: Batch, noise: UpdateNoise) -> dict[str, torch.Tensor]:
        """`update` with its noise given and its metrics left as 0-d tensors (no host synchronisation).

        Dropout masks, where the config has dropout, still come from the learner's generator.
        """
        b, utd = self.config.batch_size, self.config.utd_ratio
        if len(batch) != b * utd:
            raise ValueError(f"SACLearner.update needs {b * utd} rows (batch x utd), got {len(batch)}")
        with torch.no_grad():
            alpha = self.temperature()  # fixed during the critic steps: the temperature moves after them
        for i in range(utd):
            members = None if noise.target_members is None else noise.target_members[i]
            mb = batch if utd == 1 else batch.slice(i * b, (i + 1) * b)
            loss, q_mean = self._critic_step(mb, noise.next_eps[i], members, alpha)
        metrics = {"losses/critic": loss, "train/q_mean": q_mean}
        # the actor's alpha is the critic steps' one: the temperature moves after the actor
        metrics |= self._actor_step(mb, noise.actor_eps, alpha)
        self.steps += 1
        return metrics

    def update(self, batch: Batch) -> dict[str, float]:
        """One learner step on `batch_rows` rows (utd_ratio minibatches); returns float metrics."""
        metrics = self.apply_update(batch, self.draw_noise())
        values = torch.stack(list(metrics.values())).tolist()  # the call's only host synchronisation
        return dict(zip(metrics, values, strict=True))

    @torch.inference_mode()
    def act(self, obs: np.ndarray, deterministic: bool = False) -> np.ndarray:
        """Actions in [-1, 1] for obs (obs_dim,) or (N, obs_dim); sampled unless `deterministic`."""
        x = torch.as_tensor(np.asarray(obs, np.float32), device=self.device)
        single = x.dim() == 1
        x = self._features(x[None] if single else x)
        a = self.actor.mode(x) if deterministic else self.actor.sample(x, self.generator)[0]
        out = a.cpu().numpy()
        return out[0] if single else out

    def save(self, path: Path) -> None:
        """Write a checkpoint directory (safetensors + JSON) from which `load` resumes exactly."""
        tensors: dict[str, torch.Tensor] = {}
        for name in self._modules():
            tensors |= {f"{name}.{k}": v for k, v in getattr(self, name).state_dict().items()}
        groups = {}
        for name in ("actor_opt", "critic_opt", "temperature_opt"):
            t, groups[name] = optimizer_tensors(getattr(self, name), name)
            tensors |= t
        tensors["generator"] = self.generator.get_state()
        state = {
            "learner": "SACLearner",
            "config": config_to_dict(self.config),
            "obs_dim": self.obs_dim,
            "action_dim": self.action_dim,
            "steps": self.steps,
            "optimizers": groups,
            "encoder": None if self.encoder is None else self.encoder.describe(),
        }
        save_checkpoint(path, tensors, state)

    @classmethod
    def load(cls, path: Path, device: str = "cpu") -> SACLearner:
        """Rebuild a learner from `save`'s directory, optimiser and generator state included."""
        tensors, state = load_checkpoint(path)
        with reading(Path(path)):
            config = checked_config(Path(path), state, "SACLearner", SACConfig)
            encoder = None
            if state.get("encoder") is not None:
                try:
                    encoder = ImageStateEncoder.from_description(state["encoder"])
                except (KeyError, TypeError, ValueError) as err:
                    raise CheckpointError(f"{path}: encoder description does not fit ({err})") from err
            learner = cls(int(state["obs_dim"]), int(state["action_dim"]), config, device, encoder=encoder)
            for name in learner._modules():
                load_module(getattr(learner, name), tensors, name, Path(path))
            for name in ("actor_opt", "critic_opt", "temperature_opt"):
                load_optimizer(getattr(learner, name), tensors, name, state["optimizers"][name])
            learner.generator.set_state(tensors["generator"])
            learner.steps = int(state["steps"])
        return learner


__all__ = ["SACLearner", "UpdateNoise"]
