"""Gradient updates per second of each learner at the paper's sizes, against a straightforward implementation.

Sizes: 256x256 networks, batch 256, planner observation of 72 values (two 32-d image embeddings + 8 state
values), 3-d action. RLPD runs with 10 critics and UTD 20 (the paper profile); one "update" below is one
critic gradient step (RLPD's learner call does 20 of them plus one actor step).

The straightforward baseline keeps one nn.Module per critic, evaluates all 10 target critics and then picks
the random 2 for the minimum, and loops over critics for the actor's ensemble mean: what a first port of
RLPD to PyTorch usually looks like. Same optimiser, same batch, same arithmetic otherwise.

    OMP_NUM_THREADS=1 .venv/bin/python bench/agents.py            # 1 thread (the CI machine shares 2 cores)
    .venv/bin/python bench/agents.py --threads 2 --seconds 5
    .venv/bin/python bench/agents.py --device cuda                # where a GPU exists
"""

from __future__ import annotations

import argparse
import copy
import itertools
import platform
import time
from collections.abc import Callable

import numpy as np
import torch
from torch import nn

from travdata.eval.agents import (
    BCConfig,
    MixedSampler,
    ReplayBuffer,
    SACConfig,
    make_learner,
    rlpd,
    rlpd_droq,
    sac,
    sac_bc,
)
from travdata.eval.agents.networks import TanhGaussianActor

OBS_DIM, ACTION_DIM, HIDDEN, BATCH = 72, 3, (256, 256), 256


class StraightforwardRLPD:
    """RLPD written the obvious way: a ModuleList of critics, every target critic evaluated."""

    def __init__(self, config: SACConfig, device: str) -> None:
        self.config, self.device = config, device
        torch.manual_seed(config.seed)
        self.actor = TanhGaussianActor(OBS_DIM, ACTION_DIM, config.hidden_dims).to(device)
        self.critics = nn.ModuleList(self._critic() for _ in range(config.num_qs)).to(device)
        self.targets = copy.deepcopy(self.critics).requires_grad_(False)
        self.log_alpha = torch.zeros((), device=device, requires_grad=True)
        self.actor_opt = torch.optim.Adam(self.actor.parameters(), lr=config.actor_lr)
        self.critic_opt = torch.optim.Adam(self.critics.parameters(), lr=config.critic_lr)
        self.alpha_opt = torch.optim.Adam([self.log_alpha], lr=config.temperature_lr)

    def _critic(self) -> nn.Module:
        layers: list[nn.Module] = []
        dims = (OBS_DIM + ACTION_DIM, *self.config.hidden_dims)
        for i, o in itertools.pairwise(dims):
            layers.append(nn.Linear(i, o))
            if self.config.critic_layer_norm:
                layers.append(nn.LayerNorm(o))
            layers.append(nn.ReLU())
        layers.append(nn.Linear(dims[-1], 1))
        return nn.Sequential(*layers)

    def update(self, batch) -> None:
        cfg, b = self.config, self.config.batch_size
        for i in range(cfg.utd_ratio):
            mb = batch.slice(i * b, (i + 1) * b)
            with torch.no_grad():
                next_a, next_logp = self.actor.sample(mb.next_obs)
                x = torch.cat([mb.next_obs, next_a], -1)
                all_q = torch.stack([t(x).squeeze(-1) for t in self.targets])  # all 10 evaluated
                pick = torch.randperm(cfg.num_qs, device=self.device)[: cfg.num_min_qs]
                next_q = all_q[pick].min(0).values - self.log_alpha.exp() * next_logp
                target = mb.reward + cfg.gamma * (1 - mb.done) * next_q
            x = torch.cat([mb.obs, mb.action], -1)
            loss = sum(((c(x).squeeze(-1) - target) ** 2).mean() for c in self.critics) / cfg.num_qs
            self.critic_opt.zero_grad()
            loss.backward()
            self.critic_opt.step()
            with torch.no_grad():
                for p, tp in zip(self.critics.parameters(), self.targets.parameters(), strict=True):
                    tp.mul_(1 - cfg.tau).add_(p, alpha=cfg.tau)
        mb = batch.slice((cfg.utd_ratio - 1) * b, cfg.utd_ratio * b)
        a, logp = self.actor.sample(mb.obs)
        x = torch.cat([mb.obs, a], -1)
        q = torch.stack([c(x).squeeze(-1) for c in self.critics]).mean(0)
        actor_loss = (self.log_alpha.exp().detach() * logp - q).mean()
        self.actor_opt.zero_grad()
        actor_loss.backward()
        self.actor_opt.step()
        alpha_loss = (self.log_alpha.exp() * (-logp.detach() + 0.5 * ACTION_DIM)).mean()
        self.alpha_opt.zero_grad()
        alpha_loss.backward()
        self.alpha_opt.step()


def sampler_for(config, device: str) -> MixedSampler:
    rng = np.random.default_rng(0)
    n = 5000
    bufs = []
    for _ in range(2):
        buf = ReplayBuffer(OBS_DIM, ACTION_DIM, n)
        f = lambda *s: rng.normal(size=s).astype(np.float32)  # noqa: E731
        buf.add_many(f(n, OBS_DIM), np.tanh(f(n, ACTION_DIM)), f(n), f(n, OBS_DIM), np.zeros(n, np.float32))
        bufs.append(buf)
    ratio = getattr(config, "offline_ratio", 1.0)
    return MixedSampler(bufs[0], bufs[1] if ratio < 1 else None, ratio, seed=0, device=device)


def time_updates(
    update: Callable, batches: list, steps_per_call: int, seconds: float, device: str
) -> tuple[float, float]:
    """Gradient steps per wall-clock second and per CPU second of this process, over `seconds`.

    On a shared machine the CPU-time rate is the steadier figure: time slices lost to other jobs do not
    count against it (with one thread it is the single-core rate).
    """
    sync = torch.cuda.synchronize if device.startswith("cuda") else (lambda: None)
    sync()
    calls, wall0, cpu0 = 0, time.perf_counter(), time.process_time()
    while time.perf_counter() - wall0 < seconds or calls == 0:
        update(batches[calls % len(batches)])
        calls += 1
    sync()
    steps = calls * steps_per_call
    return steps / (time.perf_counter() - wall0), steps / (time.process_time() - cpu0)


def interleaved(
    variants: dict[str, Callable], batches: list, steps: int, seconds: float, rounds: int, device: str
) -> dict[str, tuple[float, float]]:
    """Median (wall, CPU) rates of each variant, timed in alternating rounds so load hits all alike."""
    for update in variants.values():  # warm-up (and, for compiled variants, compilation)
        update(batches[0])
        update(batches[1])
    results: dict[str, list[tuple[float, float]]] = {name: [] for name in variants}
    for _ in range(rounds):
        for name, update in variants.items():
            results[name].append(time_updates(update, batches, steps, seconds / rounds, device))
    return {
        name: (float(np.median([w for w, _ in v])), float(np.median([c for _, c in v]))) for name, v in results.items()
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--seconds", type=float, default=12.0, help="timing window per variant")
    parser.add_argument("--rounds", type=int, default=6, help="alternating timing rounds per variant")
    parser.add_argument("--device", default="cpu")
    parser.add_argument("--utd", type=int, default=20, help="RLPD's UTD ratio (paper profile: 20)")
    parser.add_argument("--no-compile", action="store_true", help="skip the torch.compile variants")
    parser.add_argument("--learners", default="RLPD,RLPD+DroQ,SAC,SAC+BC,BC", help="comma-separated subset")
    args = parser.parse_args()
    torch.set_num_threads(args.threads)
    dev = args.device
    print(
        f"# torch {torch.__version__}, {platform.processor() or platform.machine()}, device {dev}, "
        f"threads {args.threads}, sizes {HIDDEN} batch {BATCH} obs {OBS_DIM} act {ACTION_DIM}"
    )
    common = {"hidden_dims": HIDDEN, "batch_size": BATCH}
    configs = {
        "RLPD": rlpd(utd_ratio=args.utd, **common),
        "RLPD+DroQ": rlpd_droq(utd_ratio=args.utd, **common),
        "SAC": sac(**common),
        "SAC+BC": sac_bc(**common),
        "BC": BCConfig(**common),
    }
    wanted = args.learners.split(",")
    unknown = sorted(set(wanted) - set(configs))
    if unknown:
        parser.error(f"unknown learners {unknown}; choose from {sorted(configs)}")
    for name, cfg in configs.items():
        if name not in wanted:
            continue
        sampler = sampler_for(cfg, dev)
        utd = getattr(cfg, "utd_ratio", 1)
        batches = [sampler.sample_updates(cfg.batch_size, utd) for _ in range(4)]
        variants: dict[str, Callable] = {"ours": make_learner(cfg, OBS_DIM, ACTION_DIM, dev).update}
        if name in ("RLPD", "SAC"):
            variants["straightforward"] = StraightforwardRLPD(cfg, dev).update
        if not args.no_compile and isinstance(cfg, SACConfig) and cfg.critic_dropout == 0.0:
            variants["compiled"] = make_learner(cfg, OBS_DIM, ACTION_DIM, dev, compile_networks=True).update
        r = interleaved(variants, batches, utd, args.seconds, args.rounds, dev)
        (ow, oc) = r["ours"]
        line = f"{name:10s} ours {ow:7.1f} upd/s ({oc:7.1f} per CPU-s)"
        if "straightforward" in r:
            bw, bc = r["straightforward"]
            line += f" | straightforward {bw:7.1f} ({bc:7.1f}) -> ours {ow / bw:.2f}x wall, {oc / bc:.2f}x CPU"
        if "compiled" in r:
            cw, cc = r["compiled"]
            line += f" | ours+torch.compile {cw:7.1f} ({cc:7.1f}) -> {cw / ow:.2f}x wall, {cc / oc:.2f}x CPU of eager"
        print(line, flush=True)


if __name__ == "__main__":
    main()
