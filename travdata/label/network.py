"""The value networks of the estimator: an MLP trunk, an optional dropout, and one linear output layer.

Both V_flat(g) and V_terrain(o|g) are `ValueNet`s. V_terrain is the locomotion critic V^c with a dropout layer
inserted right before its output layer (the paper's Fig. 3 (iii)); because the dropout sits there, everything
below it (the "trunk") is deterministic and Monte Carlo dropout only has to resample the last layer.

Dropout is *inverted* dropout, as torch implements it: in training/sampling mode each trunk feature is kept
with probability 1 - p and scaled by 1 / (1 - p); with dropout off the trunk features pass unchanged.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from travdata.errors import EstimatorError

ACTIVATIONS = ("elu", "relu", "tanh", "leaky_relu", "selu", "silu", "identity")
"""Hidden-layer nonlinearities an estimator file may name (legged_gym / rsl_rl use elu)."""


def make_activation(name: str) -> nn.Module:
    """The torch module for an activation name in ACTIVATIONS."""
    table = {
        "elu": nn.ELU,
        "relu": nn.ReLU,
        "tanh": nn.Tanh,
        "leaky_relu": nn.LeakyReLU,
        "selu": nn.SELU,
        "silu": nn.SiLU,
        "identity": nn.Identity,
    }
    if name not in table:
        raise EstimatorError(f"unknown activation {name!r}; expected one of {ACTIVATIONS}")
    return table[name]()


@dataclass(frozen=True)
class Normalizer:
    """Input normalisation (x - mean) / (std + eps), as rsl_rl's EmpiricalNormalization applies it."""

    mean: torch.Tensor
    """(D,) float32."""
    std: torch.Tensor
    """(D,) float32."""
    eps: float = 1e-2


class ValueNet(nn.Module):
    """Scalar value MLP: [normaliser] -> trunk (Linear, act)* -> [dropout p] -> head Linear(H, 1).

    Args:
        layers: (weight, bias) of every Linear in order, the last one being the output layer (1, H).
        activation: hidden nonlinearity, applied after every Linear but the last.
        dropout_p: dropout rate right before the output layer (0 for none).
        normalizer: optional input normalisation.
    """

    def __init__(
        self,
        layers: Sequence[tuple[torch.Tensor, torch.Tensor]],
        activation: str = "elu",
        dropout_p: float = 0.0,
        normalizer: Normalizer | None = None,
    ) -> None:
        super().__init__()
        if not layers:
            raise EstimatorError("a value network needs at least one linear layer")
        if not 0.0 <= dropout_p < 1.0:
            raise EstimatorError(f"dropout rate must be in [0, 1), got {dropout_p}")
        _check_chain(layers)
        if layers[-1][0].shape[0] != 1:
            raise EstimatorError(
                f"the output layer must produce one value, found weight shape {tuple(layers[-1][0].shape)}"
            )
        modules: list[nn.Module] = []
        for weight, bias in layers[:-1]:
            modules += [_linear(weight, bias), make_activation(activation)]
        self.trunk = nn.Sequential(*modules)
        self.head = _linear(*layers[-1])
        self.activation = activation
        self.dropout_p = float(dropout_p)
        self.norm_eps = normalizer.eps if normalizer is not None else 0.0
        has_norm = normalizer is not None
        in_size = layers[0][0].shape[1]
        self.register_buffer(
            "norm_mean", normalizer.mean.reshape(-1).float().clone() if has_norm else torch.zeros(in_size)
        )
        self.register_buffer(
            "norm_std", normalizer.std.reshape(-1).float().clone() if has_norm else torch.ones(in_size)
        )
        self.has_normalizer = has_norm
        if self.norm_mean.shape[0] != in_size or self.norm_std.shape[0] != in_size:
            raise EstimatorError(
                f"normaliser has {self.norm_mean.shape[0]} values, the first layer expects {in_size} inputs"
            )

    @property
    def input_size(self) -> int:
        """Number of input values the first layer expects."""
        return int(self.head.in_features if not len(self.trunk) else self.trunk[0].in_features)

    @property
    def hidden_sizes(self) -> list[int]:
        """Output widths of the trunk's Linear layers (the last one is the width H the dropout acts on)."""
        return [m.out_features for m in self.trunk if isinstance(m, nn.Linear)]

    def normalize(self, x: torch.Tensor) -> torch.Tensor:
        """Apply the input normaliser (identity when there is none)."""
        if not self.has_normalizer:
            return x
        return (x - self.norm_mean) / (self.norm_std + self.norm_eps)

    def features(self, x: torch.Tensor) -> torch.Tensor:
        """Trunk output h (N, H): everything below the dropout, deterministic."""
        return self.trunk(self.normalize(x))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """One pass (N,) with dropout applied when the module is in training mode, off otherwise."""
        h = self.features(x)
        if self.dropout_p > 0.0:
            h = F.dropout(h, self.dropout_p, training=self.training)
        return self.head(h).squeeze(-1)

    def linear_layers(self) -> list[tuple[torch.Tensor, torch.Tensor]]:
        """(weight, bias) of every Linear in order, head last (detached copies)."""
        mods = [m for m in self.trunk if isinstance(m, nn.Linear)] + [self.head]
        return [(m.weight.detach().clone(), m.bias.detach().clone()) for m in mods]

    def normalizer(self) -> Normalizer | None:
        """The input normaliser, if any."""
        if not self.has_normalizer:
            return None
        return Normalizer(self.norm_mean.clone(), self.norm_std.clone(), self.norm_eps)

    def with_dropout(self, p: float) -> ValueNet:
        """A copy of this network with dropout rate p before its output layer (Algorithm 1's initialisation)."""
        return ValueNet(self.linear_layers(), self.activation, p, self.normalizer())


def mlp_init(sizes: Sequence[int], activation: str = "elu", dropout_p: float = 0.0, seed: int = 0) -> ValueNet:
    """A freshly initialised ValueNet with layer widths `sizes` = (in, hidden..., 1), torch's default init."""
    if len(sizes) < 2 or sizes[-1] != 1:
        raise EstimatorError(f"layer sizes must run from the input width to 1, got {list(sizes)}")
    gen = torch.Generator().manual_seed(seed)
    layers = []
    for n_in, n_out in itertools.pairwise(sizes):
        bound = 1.0 / n_in**0.5
        w = (torch.rand(n_out, n_in, generator=gen) * 2 - 1) * bound
        b = (torch.rand(n_out, generator=gen) * 2 - 1) * bound
        layers.append((w, b))
    return ValueNet(layers, activation, dropout_p)


def layers_from_state_dict(state: Mapping[str, torch.Tensor], prefix: str) -> list[tuple[torch.Tensor, torch.Tensor]]:
    """Linear layers `<prefix><i>.weight` / `<prefix><i>.bias` of a Sequential's state dict, ordered by i.

    Raises EstimatorError naming the prefix and the keys found when there are none or a bias is missing.
    """
    indices = []
    for key in state:
        if key.startswith(prefix) and key.endswith(".weight"):
            middle = key[len(prefix) : -len(".weight")]
            if middle.isdigit():
                indices.append(int(middle))
    if not indices:
        sample = ", ".join(sorted(state)[:8]) or "none"
        raise EstimatorError(f"no linear layers named '{prefix}<i>.weight' found (keys: {sample}, ...)")
    layers = []
    for i in sorted(indices):
        w = state[f"{prefix}{i}.weight"]
        b_key = f"{prefix}{i}.bias"
        if b_key not in state:
            raise EstimatorError(f"layer {prefix}{i} has a weight but no bias ({b_key} missing)")
        if w.ndim != 2:
            raise EstimatorError(f"{prefix}{i}.weight has shape {tuple(w.shape)}; only Linear layers are supported")
        layers.append((w.detach().float(), state[b_key].detach().float()))
    return layers


def _linear(weight: torch.Tensor, bias: torch.Tensor) -> nn.Linear:
    layer = nn.Linear(weight.shape[1], weight.shape[0])
    with torch.no_grad():
        layer.weight.copy_(weight)
        layer.bias.copy_(bias.reshape(-1))
    return layer


def _check_chain(layers: Sequence[tuple[torch.Tensor, torch.Tensor]]) -> None:
    for i, (w, b) in enumerate(layers):
        if w.ndim != 2 or b.reshape(-1).shape[0] != w.shape[0]:
            raise EstimatorError(
                f"layer {i}: weight {tuple(w.shape)} and bias {tuple(b.shape)} do not form a Linear layer"
            )
        if i and layers[i - 1][0].shape[0] != w.shape[1]:
            raise EstimatorError(
                f"layer {i} expects {w.shape[1]} inputs but layer {i - 1} produces {layers[i - 1][0].shape[0]}"
            )


__all__ = ["ACTIVATIONS", "Normalizer", "ValueNet", "layers_from_state_dict", "make_activation", "mlp_init"]
