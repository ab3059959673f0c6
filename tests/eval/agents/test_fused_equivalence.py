"""The fused update path equals a plain per-critic implementation of the same update (two calls, UTD 3).

The reference below keeps every critic as its own list of tensors, applies LayerNorm through
`torch.nn.functional.layer_norm` with that critic's gain and offset, scales dropout the textbook way,
loops over critics for the ensemble minimum and mean, and uses PyTorch's default (unfused) Adam on
separate tensors. It takes the learner's initial weights, its pre-drawn noise and, for dropout, a copy of
its generator (masks are drawn in the learner's order: target critics, online critics per critic step,
then the critics in the actor step).

Tolerance: float32 arithmetic in a different order; after two calls (3 critic steps, one actor and one
temperature step each, Adam at lr 3e-4) losses agree to rtol 1e-5 and parameters to atol 2e-6 (measured
differences are ~1e-7); a wrong sign, a missed member or a skipped scale gives errors of 1e-4 and more.
Two calls; see CALLS for what parameter checks after Adam cannot see.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import torch
from torch.nn import functional as F

from travdata.eval.agents import MixedSampler, ReplayBuffer, SACConfig, SACLearner, rlpd, sac, sac_bc
from travdata.eval.agents.networks import (
    LOG_STD_MAX,
    LOG_STD_MIN,
    EnsembleCritic,
    TanhGaussianActor,
    dropout_mask,
    dropout_scale,
)

OBS, ACT = 5, 2
SMALL = {"hidden_dims": (32, 32), "batch_size": 16, "utd_ratio": 3}
LOSS_RTOL = 1e-5
PARAM_ATOL = 2e-6


@pytest.fixture(autouse=True)
def _one_thread() -> None:
    torch.set_num_threads(1)


def filled(n: int, seed: int) -> ReplayBuffer:
    rng = np.random.default_rng(seed)
    buf = ReplayBuffer(OBS, ACT, n)
    f32 = lambda *s: rng.normal(size=s).astype(np.float32)  # noqa: E731
    buf.add_many(f32(n, OBS), np.tanh(f32(n, ACT)), f32(n), f32(n, OBS), (rng.random(n) < 0.2).astype(np.float32))
    return buf


class PerCriticSAC:
    """One SAC-family update written plainly: per-critic tensors, Python loops, unfused Adam."""

    def __init__(self, learner: SACLearner, generator: torch.Generator) -> None:
        self.cfg, self.gen = learner.config, generator
        self.target_entropy = learner.target_entropy
        n = self.cfg.num_qs
        self.critics = [self._split(learner.critic, i) for i in range(n)]
        self.targets = [self._split(learner.target_critic, i) for i in range(n)]
        self.actor = [p.detach().clone().requires_grad_() for p in learner.actor.parameters()]
        self.log_alpha = learner.temperature.log_alpha.detach().clone().requires_grad_()
        params = [p for c in self.critics for p in c.values()]
        self.critic_opt = torch.optim.Adam(params, lr=self.cfg.critic_lr, foreach=False)
        self.actor_opt = torch.optim.Adam(self.actor, lr=self.cfg.actor_lr, foreach=False)
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=self.cfg.temperature_lr, foreach=False)

    @staticmethod
    def _split(ensemble, i: int) -> dict[str, torch.Tensor]:
        """Critic i's own tensors: weights (in, out), biases and LayerNorm gain/offset as (out,)."""
        out = {}
        for j, layer in enumerate(ensemble.layers):
            out[f"w{j}"], out[f"b{j}"] = layer.weight[i].clone(), layer.bias[i, 0].clone()
            if ensemble.norms is not None:
                norm = ensemble.norms[j]
                out[f"g{j}"], out[f"o{j}"] = norm.weight[i, 0].clone(), norm.bias[i, 0].clone()
        out["wh"], out["bh"] = ensemble.head.weight[i].clone(), ensemble.head.bias[i, 0].clone()
        return {k: v.detach().requires_grad_() for k, v in out.items()}

    def q(self, c: dict[str, torch.Tensor], x: torch.Tensor, masks: list[torch.Tensor] | None) -> torch.Tensor:
        """Q-values (B,) of one critic; masks[j] (B, hidden) is True where layer j's unit is dropped."""
        for j in range(len(self.cfg.hidden_dims)):
            x = x @ c[f"w{j}"] + c[f"b{j}"]
            if masks is not None:
                x = x * (~masks[j]) * dropout_scale(self.cfg.critic_dropout)
            if self.cfg.critic_layer_norm:
                x = F.layer_norm(x, x.shape[-1:], c[f"g{j}"], c[f"o{j}"], eps=1e-5)
            x = torch.relu(x)
        return (x @ c["wh"] + c["bh"]).squeeze(-1)

    def masks(self, k: int, batch: int) -> list[list[torch.Tensor]] | None:
        """Dropout masks of k stacked critics, as the learner draws them; [critic][layer] -> (B, hidden)."""
        if self.cfg.critic_dropout <= 0.0:
            return None
        layers = [dropout_mask((k, batch, h), self.cfg.critic_dropout, self.gen, "cpu") for h in self.cfg.hidden_dims]
        return [[m[i] for m in layers] for i in range(k)]

    def policy(self, obs: torch.Tensor, eps: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(tanh-squashed sample, its log-probability, tanh(mean)) of the actor MLP."""
        x = obs
        weights = self.actor[0::2]
        biases = self.actor[1::2]
        for j, (w, b) in enumerate(zip(weights, biases, strict=True)):
            x = F.linear(x, w, b)
            if j < len(weights) - 1:
                x = torch.relu(x)
        mean, log_std = x.chunk(2, dim=-1)
        log_std = log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)
        pre = mean + log_std.exp() * eps
        gauss = (-0.5 * eps**2 - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)
        squash = torch.log(1 - torch.tanh(pre) ** 2 + 1e-12).sum(-1)
        return torch.tanh(pre), gauss - squash, torch.tanh(mean)

    def update(self, batch, noise) -> dict[str, float]:
        cfg, b = self.cfg, self.cfg.batch_size
        alpha = self.log_alpha.exp().detach()
        for i in range(cfg.utd_ratio):
            mb = batch.slice(i * b, (i + 1) * b)
            members = range(cfg.num_qs) if noise.target_members is None else noise.target_members[i].tolist()
            with torch.no_grad():
                next_a, next_logp, _ = self.policy(mb.next_obs, noise.next_eps[i])
                x = torch.cat([mb.next_obs, next_a], -1)
                tmasks = self.masks(len(members), b)
                qs = [self.q(self.targets[m], x, None if tmasks is None else tmasks[j]) for j, m in enumerate(members)]
                next_q = torch.stack(qs).min(0).values
                if cfg.backup_entropy:
                    next_q = next_q - alpha * next_logp
                target = mb.reward + cfg.gamma * (1 - mb.done) * next_q
            x = torch.cat([mb.obs, mb.action], -1)
            cmasks = self.masks(cfg.num_qs, b)
            qs = [self.q(c, x, None if cmasks is None else cmasks[j]) for j, c in enumerate(self.critics)]
            loss = sum(((q - target) ** 2).mean() for q in qs) / cfg.num_qs
            self.critic_opt.zero_grad()
            loss.backward()
            self.critic_opt.step()
            with torch.no_grad():
                for c, t in zip(self.critics, self.targets, strict=True):
                    for k in c:
                        t[k].mul_(1 - cfg.tau).add_(cfg.tau * c[k])
            metrics = {"losses/critic": loss.item(), "train/q_mean": torch.stack(qs).mean().item()}
        a, logp, mode = self.policy(mb.obs, noise.actor_eps)
        x = torch.cat([mb.obs, a], -1)
        amasks = self.masks(cfg.num_qs, b)
        q = torch.stack([self.q(c, x, None if amasks is None else amasks[j]) for j, c in enumerate(self.critics)])
        q = q.mean(0)
        actor_loss = (alpha * logp - q).mean()
        metrics |= {"losses/actor": actor_loss.item(), "train/entropy": -logp.mean().item()}
        if cfg.bc_weight > 0:
            bc = ((mode - mb.action) ** 2).mean(-1)[mb.offline > 0].mean()
            actor_loss = cfg.bc_weight / q.abs().mean().detach() * actor_loss + bc
            metrics["losses/bc"] = bc.item()
        self.actor_opt.zero_grad()
        actor_loss.backward()
        self.actor_opt.step()
        temp_loss = (self.log_alpha.exp() * (-logp.detach() - self.target_entropy)).mean()
        self.alpha_opt.zero_grad()
        temp_loss.backward()
        self.alpha_opt.step()
        metrics |= {"losses/temperature": temp_loss.item(), "train/alpha": self.log_alpha.exp().item()}
        return metrics


CASES = {
    "rlpd": rlpd(**SMALL, num_qs=5),
    "rlpd_dropout": rlpd(**SMALL, num_qs=5, critic_dropout=0.1),
    "rlpd_no_backup": rlpd(**SMALL, num_qs=5, backup_entropy=False),
    "sac": sac(**SMALL),
    "sac_dropout_no_norm": sac(**SMALL, critic_dropout=0.1),
    "sac_bc": sac_bc(**SMALL),
}


CALLS = 2
"""Learner calls compared: the second call's losses and targets come from parameters the first one moved.
Adam's steps are blind to a gradient scaled by a constant per tensor, so the written-out backwards are
checked at the gradient level too, in float64 (the tests at the end of this file)."""


def one_update(config: SACConfig) -> tuple[SACLearner, PerCriticSAC, dict, dict]:
    """CALLS learner calls of the fused path and of the reference on the same batches and noise."""
    learner = SACLearner(OBS, ACT, config)
    sampler = MixedSampler(filled(200, 0), filled(200, 1), config.offline_ratio, seed=3)
    reference = PerCriticSAC(learner, torch.Generator().set_state(learner.generator.get_state()))
    for _ in range(CALLS):
        batch = sampler.sample_updates(config.batch_size, config.utd_ratio)
        noise = learner.draw_noise()
        reference.gen.set_state(learner.generator.get_state())  # the draw above came from the learner's
        fused = {k: v.item() for k, v in learner.apply_update(batch, noise).items()}
        plain = reference.update(batch, noise)
    return learner, reference, fused, plain


@pytest.mark.parametrize("name", list(CASES))
def test_fused_update_matches_the_per_critic_reference(name: str) -> None:
    learner, reference, fused, plain = one_update(CASES[name])
    assert fused.keys() == plain.keys()
    for key in fused:
        assert fused[key] == pytest.approx(plain[key], rel=LOSS_RTOL, abs=1e-7), key
    for i, critic in enumerate(reference.critics):
        for key, value in PerCriticSAC._split(learner.critic, i).items():
            torch.testing.assert_close(value, critic[key], rtol=0, atol=PARAM_ATOL, msg=f"critic {i} {key}")
    for i, target in enumerate(reference.targets):
        for key, value in PerCriticSAC._split(learner.target_critic, i).items():
            torch.testing.assert_close(value, target[key], rtol=0, atol=PARAM_ATOL, msg=f"target {i} {key}")
    for mine, theirs in zip(learner.actor.parameters(), reference.actor, strict=True):
        torch.testing.assert_close(mine, theirs, rtol=0, atol=PARAM_ATOL)
    torch.testing.assert_close(learner.temperature.log_alpha, reference.log_alpha, rtol=0, atol=PARAM_ATOL)


def test_the_update_moves_every_critic_tensor() -> None:
    """Guards the comparison above: it proves something only if one call changes every tensor it checks."""
    config = CASES["rlpd"]
    before = PerCriticSAC._split(SACLearner(OBS, ACT, config).critic, 0)
    learner, _, _, _ = one_update(config)
    after = PerCriticSAC._split(learner.critic, 0)
    assert all((before[k] - after[k]).abs().max() > 10 * PARAM_ATOL for k in before)


@pytest.mark.parametrize("needs", ["params", "action", "obs_and_action"])
def test_plain_critic_backward_matches_autograd(needs: str) -> None:
    """The written-out backward of the plain critic (SAC, SAC + BC) against autograd on the same layers.

    Asking for every member by index takes the module's general path, whose backward autograd derives;
    in float64 both agree to 1e-12, so a wrong transpose, mask or missed input gradient shows at once.
    """
    torch.manual_seed(0)
    critic = EnsembleCritic(OBS, ACT, (16, 16), n=3).double()
    obs, action = torch.randn(9, OBS, dtype=torch.float64), torch.randn(9, ACT, dtype=torch.float64)
    weight = torch.randn(3, 9, dtype=torch.float64)  # a loss that weighs every Q-value differently
    critic.requires_grad_(needs == "params")
    obs.requires_grad_(needs == "obs_and_action")
    action.requires_grad_(needs != "params")
    inputs = [t for t in (obs, action, *critic.parameters()) if t.requires_grad]
    fast = torch.autograd.grad((critic(obs, action) * weight).sum(), inputs)
    general = torch.autograd.grad((critic(obs, action, members=torch.arange(3)) * weight).sum(), inputs)
    for a, b in zip(fast, general, strict=True):
        torch.testing.assert_close(a, b, rtol=0, atol=1e-12)


def test_actor_sample_backward_matches_autograd() -> None:
    """The actor's written-out squashed-Gaussian backward against autograd on the textbook formula (float64).

    Raw log stds are spread past both clamp bounds, and the loss weighs action, log-probability and mode
    differently, so every path of the backward is checked; agreement is to 1e-10.
    """
    torch.manual_seed(0)
    actor = TanhGaussianActor(OBS, ACT, (16, 16)).double()
    with torch.no_grad():
        actor.net[-1].bias[ACT:] = torch.tensor([-12.0, 3.0])  # one raw log std below, one above the clamp
        actor.net[-1].weight[ACT] *= 0.01  # ... and kept there for most rows
    obs, eps = torch.randn(9, OBS, dtype=torch.float64), torch.randn(9, ACT, dtype=torch.float64)
    w = torch.randn(3, 9, ACT, dtype=torch.float64)

    def textbook(obs: torch.Tensor):
        mean, log_std = actor.net(obs).chunk(2, dim=-1)
        log_std = log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)
        pre = mean + log_std.exp() * eps
        gauss = (-0.5 * eps**2 - log_std - 0.5 * math.log(2 * math.pi)).sum(-1)
        squash = (2.0 * (math.log(2.0) - pre - F.softplus(-2.0 * pre))).sum(-1)  # log(1 - tanh(pre)^2)
        return torch.tanh(pre), gauss - squash, torch.tanh(mean)

    params = list(actor.parameters())
    results = []
    for f in (lambda o: actor.sample_and_mode(o, eps=eps), textbook):
        action, logp, mode = f(obs)
        loss = (action * w[0]).sum() + (logp * w[1, :, 0]).sum() + (mode * w[2]).sum()
        results.append((action, logp, mode, *torch.autograd.grad(loss, params)))
    for mine, theirs in zip(*results, strict=True):
        torch.testing.assert_close(mine, theirs, rtol=0, atol=1e-10)
