"""Fitting V_flat and V_terrain to Monte Carlo returns (Algorithm 1, first two blocks), from arrays only.

The simulator-driven orchestration (which rollouts, which terrains) lives in `travdata.eval.estimator_fit`;
this module only knows arrays, so a critic and rollouts brought from elsewhere fit the same way:

* `discounted_returns`: R_k = sum_j gamma^j r_{k+j} within each episode (optionally bootstrapped at a cut);
* `fit_v_flat`: a fresh MLP g -> R on flat-ground rollouts;
* `fine_tune_v_terrain`: the critic V^c with dropout inserted right before its output layer, trained with the
  dropout on to fit R on complex-terrain rollouts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from travdata.errors import EstimatorError
from travdata.label.network import ValueNet, mlp_init


@dataclass(frozen=True)
class TrainConfig:
    """Regression settings shared by V_flat and V_terrain."""

    epochs: int = 30
    """Passes over the training set."""
    batch_size: int = 512
    lr: float = 1e-3
    """Adam learning rate."""
    weight_decay: float = 0.0
    holdout: float = 0.2
    """Fraction of episodes held out to report R^2."""
    seed: int = 0


@dataclass(frozen=True)
class FitResult:
    """A fitted network and its metrics (R^2 on the held-out episodes, train loss)."""

    net: ValueNet
    r2_train: float
    r2_holdout: float
    final_loss: float


def discounted_returns(
    rewards: np.ndarray, episode: np.ndarray, gamma: float, bootstrap: np.ndarray | None = None
) -> np.ndarray:
    """Per-step discounted return (N,) of rewards (N,) within contiguous episodes (N,).

    `bootstrap` (N,) optionally gives a value estimate added, discounted, after each episode's last step
    (for episodes cut by a time limit rather than ended by a fall).
    """
    r = np.asarray(rewards, np.float64).reshape(-1)
    ep = np.asarray(episode).reshape(-1)
    if r.shape != ep.shape:
        raise EstimatorError(f"returns: {r.shape[0]} rewards but {ep.shape[0]} episode ids")
    if not 0.0 <= gamma < 1.0:
        raise EstimatorError(f"discount gamma must be in [0, 1), got {gamma}")
    out = np.empty_like(r)
    running = 0.0
    for k in range(len(r) - 1, -1, -1):
        if k == len(r) - 1 or ep[k + 1] != ep[k]:
            running = 0.0 if bootstrap is None else float(bootstrap[k])
        running = r[k] + gamma * running
        out[k] = running
    return out


def r2_score(pred: np.ndarray, target: np.ndarray) -> float:
    """Coefficient of determination 1 - SS_res / SS_tot (nan when the target is constant or empty)."""
    pred, target = np.asarray(pred, np.float64), np.asarray(target, np.float64)
    ss_tot = float(np.sum((target - target.mean()) ** 2)) if target.size else 0.0
    if ss_tot == 0.0:
        return float("nan")
    return 1.0 - float(np.sum((target - pred) ** 2)) / ss_tot


def split_episodes(episode: np.ndarray, holdout: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Boolean masks (train, held-out) over frames, splitting whole episodes."""
    ep = np.asarray(episode).reshape(-1)
    ids = np.unique(ep)
    rng = np.random.default_rng(seed)
    n_hold = round(holdout * len(ids)) if len(ids) > 1 else 0
    held = rng.choice(ids, size=n_hold, replace=False) if n_hold else np.array([], ids.dtype)
    hold_mask = np.isin(ep, held)
    return ~hold_mask, hold_mask


def fit_v_flat(
    commands: np.ndarray,
    returns: np.ndarray,
    episode: np.ndarray,
    hidden: tuple[int, ...] = (64, 64),
    config: TrainConfig = TrainConfig(),
) -> FitResult:
    """A fresh ELU MLP V_flat(g) (3 -> hidden -> 1) fitted to flat-ground returns (N,) for commands (N, 3)."""
    g = np.asarray(commands, np.float32)
    if g.ndim != 2 or g.shape[1] != 3:
        raise EstimatorError(f"V_flat is fitted on commands of shape (N, 3), got {g.shape}")
    net = mlp_init((3, *hidden, 1), "elu", 0.0, seed=config.seed)
    return _regress(net, g, returns, episode, config)


def fine_tune_v_terrain(
    critic: ValueNet,
    obs: np.ndarray,
    returns: np.ndarray,
    episode: np.ndarray,
    dropout_p: float = 0.1,
    config: TrainConfig = TrainConfig(),
) -> FitResult:
    """V_terrain: a copy of the critic with dropout p before its output layer, fine-tuned (dropout on) on R."""
    if not 0.0 < dropout_p < 1.0:
        raise EstimatorError(f"V_terrain needs a dropout rate in (0, 1), got {dropout_p}")
    x = np.asarray(obs, np.float32)
    if x.ndim != 2 or x.shape[1] != critic.input_size:
        raise EstimatorError(f"the critic expects inputs (N, {critic.input_size}), the rollouts give {x.shape}")
    return _regress(critic.with_dropout(dropout_p), x, returns, episode, config)


def _regress(net: ValueNet, x: np.ndarray, y: np.ndarray, episode: np.ndarray, cfg: TrainConfig) -> FitResult:
    y = np.asarray(y, np.float32).reshape(-1)
    if len(y) != len(x):
        raise EstimatorError(f"{len(x)} inputs but {len(y)} returns")
    train, hold = split_episodes(episode, cfg.holdout, cfg.seed)
    xt, yt = torch.from_numpy(x[train]), torch.from_numpy(y[train])
    if len(xt) == 0:
        raise EstimatorError("no training frames left after the held-out split")
    gen = torch.Generator().manual_seed(cfg.seed)
    opt = torch.optim.Adam(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    loss_value = float("nan")
    net.train()
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(cfg.seed)
        for _ in range(cfg.epochs):
            perm = torch.randperm(len(xt), generator=gen)
            for start in range(0, len(xt), cfg.batch_size):
                idx = perm[start : start + cfg.batch_size]
                loss = torch.mean((net(xt[idx]) - yt[idx]) ** 2)
                opt.zero_grad()
                loss.backward()
                opt.step()
                loss_value = float(loss.detach())
    net.eval()
    with torch.no_grad():
        pred = net(torch.from_numpy(x)).numpy()
    return FitResult(
        net=net,
        r2_train=r2_score(pred[train], y[train]),
        r2_holdout=r2_score(pred[hold], y[hold]) if hold.any() else float("nan"),
        final_loss=loss_value,
    )


__all__ = [
    "FitResult",
    "TrainConfig",
    "discounted_returns",
    "fine_tune_v_terrain",
    "fit_v_flat",
    "r2_score",
    "split_episodes",
]
