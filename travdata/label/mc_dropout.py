"""Monte Carlo dropout inference of V_terrain: mean and standard deviation over dropout passes.

Four ways to get the same figures (Algorithm 1, last block):

* ``naive``: n full forward passes with dropout on, as the paper describes;
* ``trunk_once``: the layers below the dropout are deterministic, so compute them once and resample only the
  output layer n times. With the same seed it draws the same masks in the same order as ``naive`` and gives
  the same numbers (up to float rounding);
* ``trunk_shared``: trunk-once with one set of n masks per chunk of frames, shared by the chunk's frames. Each
  frame's n values are still n independent dropout passes (the same per-frame distribution), but sampling
  errors of frames in one chunk are correlated (T and sigma may step at chunk boundaries). It avoids drawing
  n x H Bernoulli numbers per frame, which on a CPU costs more than the trunk itself: on one core,
  trunk_once runs at 4-5x the time of one plain pass, trunk_shared and closed_form at about 1x
  (bench/relabel.py). A sampler drawing 8 units' mask pattern from one uniform was tried and measured
  no faster (searchsorted and gathers dominate);
* ``closed_form``: the limit n -> infinity. With inverted dropout y = b + sum_i w_i h_i m_i / (1 - p),
  m_i ~ Bernoulli(1 - p) independent, so E[y] = w.h + b and Var[y] = p / (1 - p) * sum_i (w_i h_i)^2.

The sampled standard deviation uses the unbiased (n - 1) estimator, so it converges to the closed form's.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F

from travdata.errors import EstimatorError
from travdata.label.estimator_file import INFERENCE_MODES, check_passes
from travdata.label.network import ValueNet

MAX_CHUNK_VALUES = 1 << 24
"""Most per-pass values (masks or outputs) one chunk of frames may hold: 64 MiB of float32."""


@dataclass(frozen=True)
class McDropoutResult:
    """Per-frame mean and standard deviation of V_terrain, float64 (N,) each."""

    mean: np.ndarray
    std: np.ndarray


def mc_dropout(
    net: ValueNet,
    x: np.ndarray | torch.Tensor,
    mode: str = "trunk_once",
    passes: int = 20,
    seed: int = 0,
    batch_size: int = 8192,
) -> McDropoutResult:
    """Mean and std of `net` over dropout passes for inputs x (N, D).

    Args:
        net: a ValueNet whose dropout sits before its output layer (dropout_p > 0 for a non-zero std).
        x: critic inputs (N, D), float.
        mode: one of INFERENCE_MODES.
        passes: n, the number of dropout samples (ignored by closed_form); at least 2.
        seed: seed of the dropout masks; the same seed gives the same masks in naive and trunk_once.
        batch_size: frames per chunk, at most; trunk_once holds passes x chunk x H mask values (naive chunks
            the same way) and trunk_shared chunk x passes outputs, so the chunk shrinks to keep that under
            MAX_CHUNK_VALUES (64 MiB of float32) however many passes are asked for.
    """
    if mode not in INFERENCE_MODES:
        raise EstimatorError(f"unknown inference mode {mode!r}; expected one of {INFERENCE_MODES}")
    if mode != "closed_form":
        check_passes(passes)
    xt = torch.as_tensor(x, dtype=torch.float32)
    if xt.ndim != 2 or xt.shape[1] != net.input_size:
        raise EstimatorError(f"V_terrain expects inputs of shape (N, {net.input_size}), found {tuple(xt.shape)}")
    hidden = net.head.weight.shape[1]
    # naive chunks like trunk_once so that both draw the same masks in the same order for any input size
    per_frame = {"trunk_once": passes * hidden, "naive": passes * hidden, "trunk_shared": passes}.get(mode, 1)
    batch_size = max(1, min(batch_size, MAX_CHUNK_VALUES // per_frame))
    means, stds = [], []
    with torch.no_grad(), torch.random.fork_rng(devices=[]):
        torch.manual_seed(seed)
        for start in range(0, xt.shape[0], batch_size):
            chunk = xt[start : start + batch_size]
            if mode == "naive":
                m, s = _naive(net, chunk, passes)
            elif mode == "trunk_once":
                m, s = _trunk_once(net, chunk, passes)
            elif mode == "trunk_shared":
                m, s = _trunk_shared(net, chunk, passes)
            else:
                m, s = _closed_form(net, chunk)
            means.append(m)
            stds.append(s)
    if not means:
        return McDropoutResult(np.zeros(0), np.zeros(0))
    return McDropoutResult(torch.cat(means).double().numpy(), torch.cat(stds).double().numpy())


def plain_forward(net: ValueNet, x: np.ndarray | torch.Tensor, batch_size: int = 8192) -> np.ndarray:
    """One deterministic pass (dropout off) (N,): the cost floor every MC mode is compared against."""
    xt = torch.as_tensor(x, dtype=torch.float32)
    outs = []
    with torch.no_grad():
        for start in range(0, xt.shape[0], batch_size):
            chunk = xt[start : start + batch_size]
            outs.append(net.head(net.features(chunk)).squeeze(-1))
    return torch.cat(outs).double().numpy() if outs else np.zeros(0)


def _naive(net: ValueNet, x: torch.Tensor, passes: int) -> tuple[torch.Tensor, torch.Tensor]:
    samples = []
    for _ in range(passes):
        h = net.features(x)
        h = F.dropout(h, net.dropout_p, training=True)
        samples.append(net.head(h).squeeze(-1))
    stacked = torch.stack(samples)
    return stacked.mean(0), stacked.std(0, unbiased=True)


def _trunk_once(net: ValueNet, x: torch.Tensor, passes: int) -> tuple[torch.Tensor, torch.Tensor]:
    h = net.features(x)  # (B, H), once
    p = net.dropout_p
    w = net.head.weight[0]  # (H,)
    contrib = h * w  # (B, H): w_i h_i
    if p == 0.0:
        y = contrib.sum(1) + net.head.bias[0]
        return y, torch.zeros_like(y)
    keep = torch.empty((passes, *h.shape), dtype=h.dtype).bernoulli_(1.0 - p)  # same draws as F.dropout
    y = torch.einsum("nbh,bh->nb", keep, contrib) / (1.0 - p) + net.head.bias[0]
    return y.mean(0), y.std(0, unbiased=True)


def _trunk_shared(net: ValueNet, x: torch.Tensor, passes: int) -> tuple[torch.Tensor, torch.Tensor]:
    contrib = net.features(x) * net.head.weight[0]  # (B, H)
    p = net.dropout_p
    if p == 0.0:
        y = contrib.sum(1) + net.head.bias[0]
        return y, torch.zeros_like(y)
    keep = torch.empty((passes, contrib.shape[1]), dtype=contrib.dtype).bernoulli_(1.0 - p)  # (n, H)
    y = contrib @ (keep.T / (1.0 - p)) + net.head.bias[0]  # (B, n)
    return y.mean(1), y.std(1, unbiased=True)


def _closed_form(net: ValueNet, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    h = net.features(x)
    p = net.dropout_p
    contrib = h * net.head.weight[0]
    mean = contrib.sum(1) + net.head.bias[0]
    var = (p / (1.0 - p)) * (contrib * contrib).sum(1)
    return mean, var.sqrt()


__all__ = ["INFERENCE_MODES", "MAX_CHUNK_VALUES", "McDropoutResult", "mc_dropout", "plain_forward"]
