"""Learner configs as frozen dataclasses; RLPD, SAC and SAC + BC are deltas of one SAC-family config.

Defaults are RLPD's published ones (Ball et al. 2023, github.com/ikostrikov/rlpd): 10 critics with a target
from the minimum over a random 2, LayerNorm critics, batch 256 half offline, lr 3e-4, tau 0.005, gamma 0.99,
initial temperature 1.0 and target entropy -|A|/2.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from travdata.errors import ConfigError


@dataclass(frozen=True)
class SACConfig:
    """One config for the SAC family (RLPD, vanilla SAC, SAC + BC); see `rlpd`, `sac`, `sac_bc`."""

    hidden_dims: tuple[int, ...] = (256, 256)
    """Hidden layer widths of the actor and of every critic."""
    num_qs: int = 10
    """Number of critics in the ensemble (RLPD: 10; SAC: 2)."""
    num_min_qs: int = 2
    """Size of the random critic subset whose minimum forms the TD target (RLPD: 2; SAC: 2 of 2)."""
    critic_layer_norm: bool = True
    """LayerNorm after every hidden critic layer (RLPD's fix for value over-estimation on offline data)."""
    critic_dropout: float = 0.0
    """Dropout rate in the critics; DroQ uses 0.01 with LayerNorm (the paper's planner: RLPD + DroQ)."""
    actor_lr: float = 3e-4
    """Adam learning rate of the actor."""
    critic_lr: float = 3e-4
    """Adam learning rate of the critics."""
    temperature_lr: float = 3e-4
    """Adam learning rate of log(alpha)."""
    gamma: float = 0.99
    """Discount factor."""
    tau: float = 0.005
    """Polyak rate of the target critics: target <- (1 - tau) target + tau online, after every critic step."""
    init_temperature: float = 1.0
    """Initial entropy weight alpha."""
    target_entropy_scale: float = 0.5
    """Target entropy is -scale * |A| (RLPD: 0.5; SAC: 1.0)."""
    backup_entropy: bool = True
    """Subtract alpha * log pi(a'|o') in the TD target (soft backup); False gives RLPD's no-entropy option."""
    utd_ratio: int = 1
    """Critic updates per `update` call, then one actor update; the batch holds utd_ratio minibatches."""
    batch_size: int = 256
    """Minibatch size of one critic update."""
    offline_ratio: float = 0.5
    """Fraction of each minibatch drawn from the offline buffer (RLPD: 0.5; vanilla SAC: 0.0)."""
    bc_weight: float = 0.0
    """TD3+BC's alpha: actor loss = alpha / mean|Q| * SAC loss + MSE(pi(o), a) on offline samples; 0 = off."""
    seed: int = 0
    """Seed of parameter initialisation, action noise, dropout and target-subset draws."""

    def __post_init__(self) -> None:
        problems = []
        if not 1 <= self.num_min_qs <= self.num_qs:
            problems.append(f"num_min_qs={self.num_min_qs} must lie in [1, num_qs={self.num_qs}]")
        if not 0.0 <= self.offline_ratio <= 1.0:
            problems.append(f"offline_ratio={self.offline_ratio} must lie in [0, 1]")
        if not 0.0 <= self.critic_dropout < 1.0:
            problems.append(f"critic_dropout={self.critic_dropout} must lie in [0, 1)")
        if self.utd_ratio < 1 or self.batch_size < 1:
            problems.append(f"utd_ratio={self.utd_ratio} and batch_size={self.batch_size} must be >= 1")
        if self.bc_weight < 0.0:
            problems.append(f"bc_weight={self.bc_weight} must be >= 0")
        if self.bc_weight > 0.0 and self.offline_ratio == 0.0:
            problems.append("bc_weight > 0 needs offline samples: set offline_ratio > 0")
        if not 0.0 < self.tau <= 1.0 or not 0.0 <= self.gamma <= 1.0:
            problems.append(f"tau={self.tau} must lie in (0, 1] and gamma={self.gamma} in [0, 1]")
        if problems:
            raise ConfigError("invalid SACConfig: " + "; ".join(problems) + ". Fix these fields.")


@dataclass(frozen=True)
class BCConfig:
    """Behaviour cloning: regress the demonstrated action on offline (observation, action) pairs."""

    hidden_dims: tuple[int, ...] = (256, 256)
    """Hidden layer widths of the policy (the same tanh-Gaussian actor as SAC; BC fits its mode)."""
    lr: float = 3e-4
    """Adam learning rate."""
    batch_size: int = 256
    """Minibatch size; every sample is offline."""
    seed: int = 0
    """Seed of parameter initialisation."""

    def __post_init__(self) -> None:
        if self.batch_size < 1 or self.lr <= 0.0:
            raise ConfigError(f"invalid BCConfig: batch_size={self.batch_size} and lr={self.lr} must be > 0.")


def rlpd(**overrides: Any) -> SACConfig:
    """RLPD with the published defaults; e.g. `rlpd(utd_ratio=20, critic_dropout=0.01)` for the paper."""
    return SACConfig(**overrides)


def rlpd_droq(**overrides: Any) -> SACConfig:
    """The paper's planner learner: RLPD with DroQ critics (dropout 0.01 + LayerNorm) at UTD 20.

    The ensemble stays RLPD's 10 critics (2 in the target); DroQ on its own uses 2 critics, which is
    `rlpd_droq(num_qs=2)`. The paper names both methods without saying which ensemble size it kept.
    """
    return SACConfig(**({"utd_ratio": 20, "critic_dropout": 0.01} | overrides))


def sac(**overrides: Any) -> SACConfig:
    """Vanilla SAC: two critics, both in the target, no LayerNorm, target entropy -|A|, no offline data."""
    base = {
        "num_qs": 2,
        "num_min_qs": 2,
        "critic_layer_norm": False,
        "target_entropy_scale": 1.0,
        "offline_ratio": 0.0,
    }
    return SACConfig(**(base | overrides))


def sac_bc(**overrides: Any) -> SACConfig:
    """SAC + BC: vanilla SAC trained on half offline batches with TD3+BC's normalised BC term (alpha 2.5)."""
    base = {
        "num_qs": 2,
        "num_min_qs": 2,
        "critic_layer_norm": False,
        "target_entropy_scale": 1.0,
        "offline_ratio": 0.5,
        "bc_weight": 2.5,
    }
    return SACConfig(**(base | overrides))


def config_to_dict(config: SACConfig | BCConfig) -> dict[str, Any]:
    """The config as JSON-ready data, tagged with its kind so `config_from_dict` can rebuild it."""
    data = dataclasses.asdict(config)
    data["hidden_dims"] = list(config.hidden_dims)
    return {"kind": type(config).__name__, "fields": data}


def config_from_dict(data: dict[str, Any], where: str) -> SACConfig | BCConfig:
    """Rebuild a config written by `config_to_dict`, rejecting unknown kinds and fields."""
    kinds: dict[str, type[SACConfig] | type[BCConfig]] = {"SACConfig": SACConfig, "BCConfig": BCConfig}
    kind = data.get("kind") if isinstance(data, dict) else None
    if kind not in kinds or not isinstance(data.get("fields"), dict):
        raise ConfigError(f"{where}: expected {{'kind': one of {sorted(kinds)}, 'fields': {{...}}}}")
    cls = kinds[kind]
    fields = dict(data["fields"])
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(fields) - known)
    if unknown:
        raise ConfigError(f"{where}: unknown {kind} fields {unknown}; known fields are {sorted(known)}")
    if "hidden_dims" in fields:
        fields["hidden_dims"] = tuple(int(h) for h in fields["hidden_dims"])
    return cls(**fields)


__all__ = ["BCConfig", "SACConfig", "config_from_dict", "config_to_dict", "rlpd", "rlpd_droq", "sac", "sac_bc"]
