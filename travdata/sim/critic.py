"""The trot controller's critic V^c: an ELU MLP fitted by TD(lambda) policy evaluation, saved as safetensors.

The network maps the 47-value legged_gym-ordered proprioceptive input (`travdata.sim.critic_input`) to the
expected discounted locomotion reward. Its layers are named as rsl_rl names its critic (``critic.0.weight``,
``critic.2.weight``, ...) so a critic trained with rsl_rl / legged_gym for this input fits the same slot.

`fit_critic` reproduces the shipped ``assets/critic.safetensors``: rollouts with random commands and
frictions, then a few rounds of regression onto lambda-returns bootstrapped from the previous round's values.
The recipe (config, input spec, fit statistics) travels in the safetensors metadata and in ``critic.json``.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from importlib import resources
from pathlib import Path

import numpy as np
import torch
from safetensors import SafetensorError, safe_open
from safetensors.torch import load_file, save_file
from torch import nn

from travdata.errors import EstimatorError
from travdata.sim.critic_input import critic_input_from_sim, default_spec
from travdata.sim.rollout import LocomotionRollouts, RolloutConfig, collect_locomotion_rollouts

CRITIC_INPUT_SIZE = 47
"""Length of the critic's input vector."""
BUILTIN_CRITIC = "critic.safetensors"
"""File name of the shipped critic inside travdata/sim/assets (its recipe is critic.json beside it)."""
RECIPE_KEY = "travdata.critic"
"""Safetensors metadata key holding the JSON recipe."""


class Critic(nn.Module):
    """V^c: ``critic`` is Linear-ELU-...-Linear(1), rsl_rl layout; forward returns values of shape (N, 1)."""

    def __init__(self, input_size: int = CRITIC_INPUT_SIZE, hidden: tuple[int, ...] = (256, 128)) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        width = input_size
        for h in hidden:
            layers += [nn.Linear(width, h), nn.ELU()]
            width = h
        layers.append(nn.Linear(width, 1))
        self.critic = nn.Sequential(*layers)
        self.input_size = input_size
        self.hidden = tuple(hidden)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Values (N, 1) for critic inputs (N, input_size)."""
        return self.critic(obs)

    def values(self, obs: np.ndarray) -> np.ndarray:
        """Numpy convenience: values (N,) float64 for inputs (N, input_size), no gradients."""
        with torch.no_grad():
            out = self.critic(torch.as_tensor(np.asarray(obs, dtype=np.float32)))
        return out[:, 0].double().numpy()


@dataclass(frozen=True)
class CriticFitConfig:
    """How `fit_critic` collects data and regresses V^c (defaults produce the shipped critic)."""

    rollout: RolloutConfig = field(
        default_factory=lambda: RolloutConfig(n_episodes=400, episode_s=10.0, push_prob_per_s=0.1, seed=0)
    )
    """Rollouts to evaluate the controller on (random commands, frictions, pushes)."""
    gamma: float = 0.99
    """Discount per 20 ms step (horizon ~2 s)."""
    lam: float = 0.95
    """TD(lambda) mixing; 1 gives Monte-Carlo returns."""
    hidden: tuple[int, ...] = (256, 128)
    """Hidden layer widths (ELU)."""
    td_rounds: int = 3
    """Regression rounds; round 0 regresses onto Monte-Carlo returns, later rounds onto lambda-returns."""
    epochs: int = 30
    """Passes over the training steps per round."""
    batch_size: int = 512
    lr: float = 1e-3
    weight_decay: float = 1e-5
    val_fraction: float = 0.2
    """Fraction of episodes held out to measure the fit."""
    seed: int = 0
    """Seeds the network initialisation, shuffling and the split."""

    def to_dict(self) -> dict:
        """JSON-ready form (nested configs included)."""
        return asdict(self)


@dataclass(frozen=True)
class CriticFitReport:
    """How well the fitted critic explains held-out returns."""

    n_train_steps: int
    n_val_steps: int
    val_rmse: float
    """RMSE between V and the held-out lambda-returns."""
    val_explained_variance: float
    """1 - Var(target - V) / Var(target) on held-out episodes."""
    val_mean_value_nominal: float
    """Mean V on held-out steps with friction >= 0.5."""
    val_mean_value_slippery: float
    """Mean V on held-out steps with friction < 0.3."""
    target_std: float

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return asdict(self)


def lambda_returns(rollouts: LocomotionRollouts, values: np.ndarray, gamma: float, lam: float) -> np.ndarray:
    """TD(lambda) targets (N,) from rewards and current `values` (N,); falls do not bootstrap, time limits do.

    At a time limit the value of the last observed state stands in for the unobserved next state.
    """
    n = rollouts.n_steps
    out = np.zeros(n)
    nxt_return = 0.0
    for i in range(n - 1, -1, -1):
        if rollouts.done[i]:
            next_value = 0.0 if rollouts.terminated[i] else float(values[i])
            nxt_return = next_value
        else:
            next_value = float(values[i + 1])
        out[i] = float(rollouts.reward[i]) + gamma * ((1.0 - lam) * next_value + lam * nxt_return)
        nxt_return = out[i]
    return out


def _train(model: Critic, x: torch.Tensor, y: torch.Tensor, cfg: CriticFitConfig, gen: torch.Generator) -> None:
    opt = torch.optim.Adam(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    n = x.shape[0]
    for _ in range(cfg.epochs):
        order = torch.randperm(n, generator=gen)
        for start in range(0, n, cfg.batch_size):
            idx = order[start : start + cfg.batch_size]
            loss = torch.mean((model(x[idx])[:, 0] - y[idx]) ** 2)
            opt.zero_grad()
            loss.backward()
            opt.step()


def fit_critic(
    config: CriticFitConfig | None = None, rollouts: LocomotionRollouts | None = None
) -> tuple[Critic, CriticFitReport]:
    """Collect rollouts (unless given) and fit V^c by TD(lambda) regression; returns critic and report."""
    cfg = config or CriticFitConfig()
    torch.manual_seed(cfg.seed)
    data = rollouts if rollouts is not None else collect_locomotion_rollouts(cfg.rollout)
    rng = np.random.default_rng(cfg.seed)
    episodes = np.unique(data.episode)
    n_val = max(1, round(cfg.val_fraction * len(episodes)))
    val_eps = rng.choice(episodes, size=n_val, replace=False)
    is_val = np.isin(data.episode, val_eps)
    x_all = torch.as_tensor(data.critic_obs, dtype=torch.float32)
    model = Critic(data.critic_obs.shape[1], cfg.hidden)
    gen = torch.Generator().manual_seed(cfg.seed)
    targets = data.discounted_returns(cfg.gamma)
    for round_ in range(cfg.td_rounds):
        if round_ > 0:
            targets = lambda_returns(data, model.values(data.critic_obs), cfg.gamma, cfg.lam)
        y_all = torch.as_tensor(targets, dtype=torch.float32)
        model.train()
        _train(model, x_all[~is_val], y_all[~is_val], cfg, gen)
    model.eval()
    values = model.values(data.critic_obs)
    final = lambda_returns(data, values, cfg.gamma, cfg.lam)
    resid = final[is_val] - values[is_val]
    nominal = is_val & (data.friction >= 0.5)
    slippery = is_val & (data.friction < 0.3)
    report = CriticFitReport(
        n_train_steps=int((~is_val).sum()),
        n_val_steps=int(is_val.sum()),
        val_rmse=float(np.sqrt(np.mean(resid**2))),
        val_explained_variance=float(1.0 - np.var(resid) / max(np.var(final[is_val]), 1e-12)),
        val_mean_value_nominal=float(values[nominal].mean()) if nominal.any() else float("nan"),
        val_mean_value_slippery=float(values[slippery].mean()) if slippery.any() else float("nan"),
        target_std=float(np.std(final[is_val])),
    )
    return model, report


def save_critic(path: Path, model: Critic, recipe: dict) -> None:
    """Write `model` to `path` (.safetensors) with `recipe` in its metadata and in a ``.json`` beside it."""
    path = Path(path)
    full = {
        "format": "travdata-critic-v1",
        "input_size": model.input_size,
        "hidden": list(model.hidden),
        "activation": "elu",
        "input_spec": default_spec().to_list(),
        **recipe,
    }
    text = json.dumps(full, indent=2, sort_keys=True)
    tensors = {k: v.detach().contiguous() for k, v in model.state_dict().items()}
    tmp = path.with_suffix(".tmp")
    save_file(tensors, str(tmp), metadata={RECIPE_KEY: text})
    tmp.replace(path)
    path.with_suffix(".json").write_text(text + "\n")


def load_critic(path: Path) -> Critic:
    """Load a critic saved by `save_critic` (or any rsl_rl-style ``critic.N.weight`` safetensors file).

    Raises EstimatorError naming the file when it is missing, not safetensors, or the layers do not chain.
    """
    path = Path(path)
    try:
        tensors = load_file(str(path))
    except (OSError, ValueError, RuntimeError, SafetensorError) as exc:
        raise EstimatorError(f"cannot read critic weights {path}: expected a safetensors file") from exc
    weights = sorted(
        (int(k.split(".")[1]), v) for k, v in tensors.items() if k.startswith("critic.") and k.endswith(".weight")
    )
    if not weights:
        raise EstimatorError(f"{path} has no 'critic.N.weight' tensors (found: {', '.join(sorted(tensors))})")
    input_size = int(weights[0][1].shape[1])
    hidden = tuple(int(w.shape[0]) for _, w in weights[:-1])
    model = Critic(input_size, hidden)
    try:
        model.load_state_dict(tensors)
    except RuntimeError as exc:
        raise EstimatorError(f"critic weights in {path} do not form an ELU MLP {input_size}-{hidden}-1") from exc
    model.eval()
    return model


def critic_recipe(path: Path) -> dict:
    """The JSON recipe stored in a critic file's metadata (empty if it has none)."""
    with safe_open(str(path), framework="pt") as handle:
        meta = handle.metadata() or {}
    return json.loads(meta[RECIPE_KEY]) if RECIPE_KEY in meta else {}


def builtin_critic_path() -> Path:
    """Path of the shipped critic file."""
    return Path(str(resources.files("travdata.sim").joinpath("assets", BUILTIN_CRITIC)))


def load_builtin_critic() -> Critic:
    """The shipped V^c of the default trot controller (input: `default_spec()`, 47 values)."""
    path = builtin_critic_path()
    if not path.exists():
        raise EstimatorError(f"the shipped critic {path} is missing; rebuild it with `travdata sim fit-critic`")
    return load_critic(path)


__all__ = [
    "BUILTIN_CRITIC",
    "CRITIC_INPUT_SIZE",
    "RECIPE_KEY",
    "Critic",
    "CriticFitConfig",
    "CriticFitReport",
    "builtin_critic_path",
    "critic_input_from_sim",
    "critic_recipe",
    "fit_critic",
    "lambda_returns",
    "load_builtin_critic",
    "load_critic",
    "save_critic",
]
