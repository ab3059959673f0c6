"""The optimiser every learner uses: Adam on PyTorch's fused kernel where the device has one."""

from __future__ import annotations

from collections.abc import Iterable

import torch


def adam(params: Iterable[torch.nn.Parameter], lr: float, device: str) -> torch.optim.Adam:
    """Adam with `fused=True` on CPU and CUDA: one kernel per step over all tensors of the group.

    Measured at RLPD's sizes on the 2-core benchmark machine: 0.8 ms per critic step instead of 3.6 ms
    for PyTorch's default (for-each) CPU Adam. Same update rule; results agree to float rounding.
    """
    fused = torch.device(device).type in ("cpu", "cuda")
    return torch.optim.Adam(params, lr=lr, fused=True if fused else None)


__all__ = ["adam"]
