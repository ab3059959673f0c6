"""Networks the learners share: batched ensemble critics, a tanh-Gaussian actor and a learned temperature.

The critic ensemble keeps one weight tensor per layer with a leading ensemble dimension, so ten critics cost
one batched matrix multiply per layer instead of ten small ones, and a subset of members (RLPD's two target
critics) can be evaluated by indexing the weights rather than running every member.
"""

from __future__ import annotations

import itertools
import math

import torch
from torch import nn
from torch.nn import functional as F

LOG_STD_MIN = -10.0
"""Lower clamp of the actor's log standard deviation (keeps log-probabilities finite)."""
LOG_STD_MAX = 2.0
"""Upper clamp of the actor's log standard deviation."""


class EnsembleLinear(nn.Module):
    """`n` independent affine maps stored as one (n, in, out) weight; input (n, B, in) or shared (B, in)."""

    def __init__(self, in_features: int, out_features: int, n: int) -> None:
        super().__init__()
        self.in_features, self.out_features, self.n = in_features, out_features, n
        self.weight = nn.Parameter(torch.empty(n, in_features, out_features))
        self.bias = nn.Parameter(torch.empty(n, 1, out_features))
        bound = 1.0 / math.sqrt(in_features)
        # torch.nn.Linear's default law (kaiming-uniform with a=sqrt(5) is U(-1/sqrt(in), 1/sqrt(in))),
        # drawn independently for every member.
        nn.init.uniform_(self.weight, -bound, bound)
        nn.init.uniform_(self.bias, -bound, bound)

    def forward(self, x: torch.Tensor, members: torch.Tensor | None = None) -> torch.Tensor:
        """Apply the members (all, or those in `members`, an int64 index vector) -> (k, B, out)."""
        weight, bias = self.weight, self.bias
        if members is not None:
            weight, bias = weight.index_select(0, members), bias.index_select(0, members)
        if x.dim() == 2:
            # a shared input becomes a stride-0 batch: one baddbmm, no broadcast add afterwards
            x = x.expand(weight.shape[0], *x.shape)
        return torch.baddbmm(bias, x, weight)


class _LayerNormReLU(torch.autograd.Function):
    """relu(LayerNorm(x) * weight + bias) for x (k, B, F) with per-member weight and bias (k, 1, F).

    Written out because the composed version (layer_norm, addcmul, relu) costs about ten passes over the
    (k, B, F) activations forward and backward, which on a CPU take as long as the layer's matrix multiply.
    Here each member is one native LayerNorm call with its affine fused (forward), and one native backward
    that returns the input, gain and offset gradients together; the ReLU is applied in place.
    """

    @staticmethod
    def forward(ctx, x: torch.Tensor, weight: torch.Tensor, bias: torch.Tensor, eps: float) -> torch.Tensor:
        k, b, f = x.shape
        out, mean, rstd = torch.empty_like(x), x.new_empty(k, b, 1), x.new_empty(k, b, 1)
        for i in range(k):
            torch.ops.aten.native_layer_norm.out(
                x[i], (f,), weight[i, 0], bias[i, 0], eps, out0=out[i], out1=mean[i], out2=rstd[i]
            )
        out.relu_()
        ctx.save_for_backward(x, weight, bias, mean, rstd, out)
        return out

    @staticmethod
    def backward(ctx, grad_out: torch.Tensor) -> tuple[torch.Tensor | None, ...]:
        x, weight, bias, mean, rstd, out = ctx.saved_tensors
        k, _, f = x.shape
        grad = torch.ops.aten.threshold_backward(grad_out, out, 0.0)
        dx, dw, db = torch.empty_like(x), torch.empty_like(weight), torch.empty_like(bias)
        # all three outputs always: the out= overload cannot skip one, and the gain/offset sums are cheap
        for i in range(k):
            torch.ops.aten.native_layer_norm_backward.out(
                grad[i], x[i], (f,), mean[i], rstd[i], weight[i, 0], bias[i, 0], [True, True, True],
                out0=dx[i], out1=dw[i, 0], out2=db[i, 0],
            )  # fmt: skip
        need = ctx.needs_input_grad
        return dx if need[0] else None, dw if need[1] else None, db if need[2] else None, None


class EnsembleLayerNorm(nn.Module):
    """LayerNorm over the feature axis with a separate gain and offset per ensemble member."""

    def __init__(self, features: int, n: int, eps: float = 1e-5) -> None:
        super().__init__()
        self.eps = eps
        self.weight = nn.Parameter(torch.ones(n, 1, features))
        self.bias = nn.Parameter(torch.zeros(n, 1, features))

    def _affine(self, members: torch.Tensor | None) -> tuple[torch.Tensor, torch.Tensor]:
        if members is None:
            return self.weight, self.bias
        return self.weight.index_select(0, members), self.bias.index_select(0, members)

    def forward(self, x: torch.Tensor, members: torch.Tensor | None = None) -> torch.Tensor:
        """Normalise x (k, B, features) and apply the members' affine parameters."""
        weight, bias = self._affine(members)
        return torch.addcmul(bias, F.layer_norm(x, x.shape[-1:], eps=self.eps), weight)

    def relu(self, x: torch.Tensor, members: torch.Tensor | None = None, scale: float = 1.0) -> torch.Tensor:
        """relu(self(scale * x)) in one fused step; `scale` is folded into eps (LayerNorm ignores a scale)."""
        weight, bias = self._affine(members)
        return _LayerNormReLU.apply(x, weight, bias, self.eps / (scale * scale))


def dropout_mask(
    shape: tuple[int, ...], p: float, generator: torch.Generator | None, device: torch.device | str
) -> torch.Tensor:
    """A bool tensor of `shape`, True where an element is dropped, each independently with probability p.

    Drawn as a Bernoulli process: the gaps between dropped positions are i.i.d. Geometric(p), so a mask of
    n elements costs about n * p random draws instead of n (at DroQ's p = 0.01, a hundredth; drawing one
    random number per element took as long as the layer's matrix multiply on CPU). Exact for any p; the
    number of drops is Binomial(n, p) and every position is dropped independently.
    """
    n = math.prod(shape)
    mask = torch.zeros(n, dtype=torch.bool, device=device)
    if p <= 0.0 or n == 0:
        return mask.view(shape)
    expected = n * p
    chunk = int(expected + 8.0 * math.sqrt(expected) + 16)  # one draw nearly always covers the mask
    start, parts = 0, []
    while start < n:  # a second draw only when the first chunk's gaps end before position n
        gaps = torch.empty(chunk, dtype=torch.int64, device=device).geometric_(p, generator=generator)
        positions = gaps.cumsum_(0).add_(start - 1)
        parts.append(positions)
        start = int(positions[-1]) + 1
    positions = torch.cat(parts) if len(parts) > 1 else parts[0]
    mask[positions[positions < n]] = True
    return mask.view(shape)


def dropout_scale(p: float) -> float:
    """The inverted-dropout factor 1 / (1 - p) that keeps each unit's expectation."""
    return 1.0 / (1.0 - p)


def seeded_dropout(x: torch.Tensor, p: float, generator: torch.Generator | None) -> torch.Tensor:
    """Inverted dropout whose mask comes from `generator`, so runs and resumed runs repeat exactly."""
    if p <= 0.0:
        return x
    return x.masked_fill(dropout_mask(tuple(x.shape), p, generator, x.device), 0.0).mul_(dropout_scale(p))


class _PlainEnsembleMLP(torch.autograd.Function):
    """Q-values (k, B) of a ReLU ensemble MLP on shared inputs obs (B, o) and action (B, a), all members.

    The critic's training and actor steps on the plain path (no LayerNorm, no dropout: SAC and SAC + BC)
    with the backward written out, because autograd's version of these few layers costs more than their
    matrix multiplies at UTD 1: here the ReLU masks are applied in place, the head's input gradient is a
    broadcast product instead of a (k, B, 1) x (k, 1, F) batched matmul, the input gradient is formed only
    for the inputs that need it (the actor step needs the 3 action columns, not the 75 of the first layer),
    and one graph node replaces about twenty.

    `params` are the layers' (weight (k, in, out), bias (k, 1, out)) in order, the head last.
    """

    @staticmethod
    def forward(ctx, obs: torch.Tensor, action: torch.Tensor, *params: torch.Tensor) -> torch.Tensor:
        weights, biases = params[0::2], params[1::2]
        k = weights[0].shape[0]
        x = torch.cat([obs, action], dim=-1)
        h = x.expand(k, *x.shape)  # stride-0 batch: one baddbmm for all members
        saved = [x]
        for w, b in zip(weights[:-1], biases[:-1], strict=True):
            h = torch.baddbmm(b, h, w).relu_()
            saved.append(h)
        q = torch.baddbmm(biases[-1], h, weights[-1]).squeeze(-1)
        ctx.obs_dim = obs.shape[-1]
        ctx.save_for_backward(*saved, *weights)
        return q

    @staticmethod
    def backward(ctx, grad_q: torch.Tensor) -> tuple[torch.Tensor | None, ...]:
        tensors = ctx.saved_tensors  # unpacked once: each access re-checks every saved tensor
        n_layers = (len(tensors) + 1) // 2  # hidden layers + head
        saved, weights = tensors[:n_layers], tensors[n_layers:]
        need = ctx.needs_input_grad
        k, o = weights[0].shape[0], ctx.obs_dim
        g = grad_q.unsqueeze(-1)  # (k, B, 1)
        grads: list[torch.Tensor | None] = [None] * (2 * n_layers)
        h_last = saved[-1]
        if need[2 + 2 * (n_layers - 1)]:
            grads[-2] = torch.bmm(h_last.transpose(1, 2), g)
        if need[3 + 2 * (n_layers - 1)]:
            grads[-1] = g.sum(1, keepdim=True)
        gh = g * weights[-1].transpose(1, 2)  # (k, B, 1) * (k, 1, F): the head's input gradient
        for j in range(n_layers - 2, -1, -1):
            torch.ops.aten.threshold_backward.grad_input(gh, saved[j + 1], 0.0, grad_input=gh)  # ReLU, in place
            layer_in = saved[j] if j > 0 else saved[0].expand(k, *saved[0].shape)
            if need[2 + 2 * j]:
                grads[2 * j] = torch.bmm(layer_in.transpose(1, 2), gh)
            if need[3 + 2 * j]:
                grads[2 * j + 1] = gh.sum(1, keepdim=True)
            if j > 0:
                gh = torch.bmm(gh, weights[j].transpose(1, 2))
        w0 = weights[0]
        g_obs = torch.bmm(gh, w0[:, :o].transpose(1, 2)).sum(0) if need[0] else None
        g_action = torch.bmm(gh, w0[:, o:].transpose(1, 2)).sum(0) if need[1] else None
        return g_obs, g_action, *grads


class EnsembleCritic(nn.Module):
    """`n` Q-functions Q_i(o, a) as one batched MLP; DroQ-style dropout and LayerNorm are options.

    Layer order per hidden layer follows DroQ/RLPD: linear -> dropout -> LayerNorm -> ReLU.
    """

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        hidden_dims: tuple[int, ...],
        n: int,
        layer_norm: bool = False,
        dropout: float = 0.0,
    ) -> None:
        super().__init__()
        self.n, self.dropout = n, dropout
        dims = (obs_dim + action_dim, *hidden_dims)
        self.layers = nn.ModuleList(EnsembleLinear(i, o, n) for i, o in itertools.pairwise(dims))
        self.norms = nn.ModuleList(EnsembleLayerNorm(o, n) for o in hidden_dims) if layer_norm else None
        self.head = EnsembleLinear(dims[-1], 1, n)

    @property
    def _plain_params(self) -> list[nn.Parameter]:
        """(weight, bias) of every layer then the head, as _PlainEnsembleMLP takes them."""
        return [p for layer in (*self.layers, self.head) for p in (layer.weight, layer.bias)]

    def forward(
        self,
        obs: torch.Tensor,
        action: torch.Tensor,
        members: torch.Tensor | None = None,
        generator: torch.Generator | None = None,
        train: bool = True,
    ) -> torch.Tensor:
        """Q-values (k, B) for obs (B, obs_dim) and action (B, action_dim); k = n or len(members).

        Dropout is active when `train` is true and the config asks for it (DroQ applies it in every
        critic evaluation during training, targets included).
        """
        drop = train and self.dropout > 0.0
        if self.norms is None and not drop and members is None and torch.is_grad_enabled():
            return _PlainEnsembleMLP.apply(obs, action, *self._plain_params)
        x = torch.cat([obs, action], dim=-1)
        scale = dropout_scale(self.dropout) if drop else 1.0
        for i, layer in enumerate(self.layers):
            x = layer(x, members)  # a fresh tensor that no backward needs: safe to change in place
            if drop:
                x.masked_fill_(dropout_mask(tuple(x.shape), self.dropout, generator, x.device), 0.0)
            if self.norms is not None:
                x = self.norms[i].relu(x, members, scale)  # the dropout scale goes into eps
            else:
                x = x.mul_(scale).relu_() if drop else x.relu_()
        return self.head(x, members).squeeze(-1)


def mlp(in_dim: int, hidden_dims: tuple[int, ...], out_dim: int) -> nn.Sequential:
    """A plain ReLU MLP (the actor's trunk)."""
    dims = (in_dim, *hidden_dims)
    layers: list[nn.Module] = []
    for i, o in itertools.pairwise(dims):
        layers += [nn.Linear(i, o), nn.ReLU(inplace=True)]  # in place on the fresh linear output
    layers.append(nn.Linear(dims[-1], out_dim))
    return nn.Sequential(*layers)


HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)
"""log sqrt(2 pi), the standard normal's log-density offset per dimension."""


class _SquashedGaussian(torch.autograd.Function):
    """(tanh(pre), log pi, tanh(mean)) from the actor's output (B, 2A) = [mean, raw log std] and noise (B, A).

    pre = mean + exp(clamp(raw log std)) * eps. log pi = sum over A of -eps^2 / 2 - log std - log sqrt(2 pi)
    - log(1 - tanh(pre)^2), the last term as 2 (log 2 - pre - softplus(-2 pre)) for stability. Written out
    with its backward because autograd records about twenty small nodes for it, each costing more than
    its arithmetic on a (256, 3) batch; the backward uses d log(1 - tanh(x)^2) / dx = -2 tanh(x).
    """

    @staticmethod
    def forward(ctx, out: torch.Tensor, eps: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        mean, raw = out.chunk(2, dim=-1)
        log_std = raw.clamp(LOG_STD_MIN, LOG_STD_MAX)
        std = log_std.exp()
        pre = torch.addcmul(mean, std, eps)
        action = torch.tanh(pre)
        log_2 = math.log(2.0)
        # -log(1 - tanh^2) = 2 (pre + softplus(-2 pre) - log 2), summed with the Gaussian terms in one pass
        squash = F.softplus(pre * -2.0).add_(pre).sub_(log_2).mul_(2.0)
        per_dim = eps.square().mul_(-0.5).sub_(log_std).sub_(HALF_LOG_2PI).add_(squash)
        mode = torch.tanh(mean)
        ctx.save_for_backward(raw, std, eps, action, mode)
        return action, per_dim.sum(-1), mode

    @staticmethod
    def backward(ctx, g_action: torch.Tensor, g_logp: torch.Tensor, g_mode: torch.Tensor):
        raw, std, eps, action, mode = ctx.saved_tensors
        g_lp = g_logp.unsqueeze(-1)
        # d log pi / d pre = 2 tanh(pre); d action / d pre = 1 - tanh(pre)^2
        g_pre = torch.addcmul(g_lp * 2.0 * action, g_action, 1.0 - action.square())
        g_mean = torch.addcmul(g_pre, g_mode, 1.0 - mode.square())
        inside = (raw >= LOG_STD_MIN) & (raw <= LOG_STD_MAX)  # the clamp passes gradient only inside
        g_log_std = (g_pre * std * eps - g_lp) * inside
        return torch.cat([g_mean, g_log_std], dim=-1), None


class TanhGaussianActor(nn.Module):
    """pi(a | o): a Gaussian squashed by tanh, so actions lie in (-1, 1) per dimension."""

    def __init__(self, obs_dim: int, action_dim: int, hidden_dims: tuple[int, ...]) -> None:
        super().__init__()
        self.net = mlp(obs_dim, hidden_dims, 2 * action_dim)

    def _mean_log_std(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        mean, log_std = self.net(obs).chunk(2, dim=-1)
        return mean, log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)

    def mode(self, obs: torch.Tensor) -> torch.Tensor:
        """The deterministic action tanh(mean), shape (B, action_dim)."""
        return torch.tanh(self._mean_log_std(obs)[0])

    def sample(self, obs: torch.Tensor, generator: torch.Generator | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        """A reparameterised sample (B, action_dim) and its log-probability (B,) under the squashed law."""
        action, logp, _ = self.sample_and_mode(obs, generator)
        return action, logp

    def sample_and_mode(
        self, obs: torch.Tensor, generator: torch.Generator | None = None, eps: torch.Tensor | None = None
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """`sample` plus the mode tanh(mean) from the same forward pass (SAC + BC needs both).

        `eps` (B, action_dim), standard normal, is the sample's noise when given (drawn ahead by the
        learner); otherwise it is drawn from `generator`.
        """
        out = self.net(obs)
        if eps is None:
            shape = (*out.shape[:-1], out.shape[-1] // 2)
            eps = torch.randn(shape, generator=generator, dtype=out.dtype, device=out.device)
        return _SquashedGaussian.apply(out, eps)


class Temperature(nn.Module):
    """SAC's entropy weight alpha = exp(log_alpha), learned towards a target entropy."""

    def __init__(self, initial: float) -> None:
        super().__init__()
        self.log_alpha = nn.Parameter(torch.tensor(math.log(initial), dtype=torch.float32))

    def forward(self) -> torch.Tensor:
        """The current alpha (a scalar tensor)."""
        return self.log_alpha.exp()


__all__ = [
    "EnsembleCritic",
    "EnsembleLayerNorm",
    "EnsembleLinear",
    "TanhGaussianActor",
    "Temperature",
    "dropout_mask",
    "dropout_scale",
    "mlp",
    "seeded_dropout",
]
