"""The optimiser every learner uses: Adam over one flat buffer per network, one fused kernel per step.

`FlatAdam` moves the parameters it is given into one contiguous tensor (each `Parameter` keeps its identity
and shape; its data becomes a view into the buffer), and gives them gradients that are views into a second
buffer. A step is then one `torch._fused_adam_` call on four flat tensors, zeroing the gradients one fill,
and the Polyak average of a target network (`lerp_flat_`) one `lerp_` over the whole buffer.

Why: at UTD 1 a learner call is a few small networks' worth of work, and `torch.optim.Adam` adds
per-parameter Python bookkeeping to every step; `FlatAdam.step` is two dispatched ops whatever the number
of tensors. Measured at bench/agents.py's sizes (one pinned core, best windows of interleaved runs): about
0.2 ms less per SAC call (three optimiser steps and the target update), 1.03x SAC and 1.14x BC steps per
CPU second. The update rule is PyTorch's fused Adam kernel itself, so results equal
`torch.optim.Adam(fused=True)` to float rounding.

The state dict has `torch.optim.Adam`'s layout (per-parameter `step`, `exp_avg`, `exp_avg_sq` and one param
group), so checkpoints written before and after this class load into either.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from typing import Any

import torch

DEFAULT_BETAS = (0.9, 0.999)
"""Adam's (beta1, beta2): PyTorch's and the RLPD reference's defaults."""
DEFAULT_EPS = 1e-8
"""Adam's epsilon (PyTorch's and optax's default)."""


def flatten_parameters(params: Sequence[torch.Tensor]) -> torch.Tensor:
    """Move `params` (one dtype and device) into one new 1-D tensor and make each a view into it, in order.

    The values are unchanged; modules holding the parameters keep working, and `load_state_dict` (which
    copies in place) writes into the buffer. Returns the buffer. Do not move the module afterwards
    (`.to(other_device)` replaces the views).
    """
    if not params:
        raise ValueError("flatten_parameters needs at least one tensor")
    dtypes, devices = {p.dtype for p in params}, {p.device for p in params}
    if len(dtypes) != 1 or len(devices) != 1:
        raise ValueError(f"flatten_parameters needs one dtype and device, got {sorted(map(str, dtypes | devices))}")
    with torch.no_grad():
        flat = torch.cat([p.detach().reshape(-1) for p in params])
        offset = 0
        for p in params:
            n = p.numel()
            p.data = flat[offset : offset + n].view_as(p)
            offset += n
    return flat


def views_like(flat: torch.Tensor, params: Sequence[torch.Tensor]) -> list[torch.Tensor]:
    """Views into `flat` with the shapes of `params`, laid out as `flatten_parameters` lays them out."""
    out, offset = [], 0
    for p in params:
        n = p.numel()
        out.append(flat[offset : offset + n].view_as(p))
        offset += n
    return out


def lerp_flat_(target: torch.Tensor, online: torch.Tensor, weight: float) -> None:
    """target <- target + weight * (online - target) over two flat buffers (a Polyak update), in place."""
    target.lerp_(online, weight)


class FlatAdam:
    """Adam (no weight decay, no AMSGrad) over parameters flattened into one buffer; see the module docstring.

    Every parameter takes part in every step: one with no gradient in a step is updated with a zero
    gradient (its moments decay), where `torch.optim.Adam` would skip it. The learners' parameters all
    receive gradients in every step of their optimiser, so the two agree there.
    """

    def __init__(
        self,
        params: Iterable[torch.nn.Parameter],
        lr: float,
        betas: tuple[float, float] = DEFAULT_BETAS,
        eps: float = DEFAULT_EPS,
    ) -> None:
        self.params = list(params)
        self.lr, self.betas, self.eps = float(lr), (float(betas[0]), float(betas[1])), float(eps)
        self.flat = flatten_parameters(self.params)
        self.grad = torch.zeros_like(self.flat)
        for p, g in zip(self.params, views_like(self.grad, self.params), strict=True):
            p.grad = g  # autograd accumulates into the view in place (backward runs without grad mode)
        self.exp_avg = torch.zeros_like(self.flat)
        self.exp_avg_sq = torch.zeros_like(self.flat)
        # float32, like torch.optim.Adam's fused state steps: the kernel reads it and the state dict saves it
        self.state_step = torch.zeros((), dtype=torch.float32, device=self.flat.device)
        self.steps = 0

    @property
    def param_groups(self) -> list[dict[str, Any]]:
        """`torch.optim.Adam`'s one param group, as its state dict lists it (hyper-parameters and ids)."""
        return [
            {
                "lr": self.lr, "betas": self.betas, "eps": self.eps, "weight_decay": 0, "amsgrad": False,
                "maximize": False, "foreach": None, "capturable": False, "differentiable": False,
                "fused": True, "decoupled_weight_decay": False, "params": list(range(len(self.params))),
            }
        ]  # fmt: skip

    def zero_grad(self, set_to_none: bool = False) -> None:
        """Zero every gradient in one fill; the gradients stay views into the buffer (`set_to_none` is ignored)."""
        self.grad.zero_()

    @torch.no_grad()
    def step(self) -> None:
        """One Adam step on all parameters: PyTorch's fused kernel once over the flat buffers."""
        self.state_step.add_(1.0)
        self.steps += 1
        torch._fused_adam_(
            [self.flat], [self.grad], [self.exp_avg], [self.exp_avg_sq], [], [self.state_step],
            lr=self.lr, beta1=self.betas[0], beta2=self.betas[1], weight_decay=0.0, eps=self.eps,
            amsgrad=False, maximize=False,
        )  # fmt: skip

    def state_dict(self) -> dict[str, Any]:
        """Moments and step count in `torch.optim.Adam`'s layout (empty state before the first step)."""
        state: dict[int, dict[str, torch.Tensor]] = {}
        if self.steps > 0:
            moments = zip(views_like(self.exp_avg, self.params), views_like(self.exp_avg_sq, self.params), strict=True)
            for i, (m, v) in enumerate(moments):
                state[i] = {"step": self.state_step.clone(), "exp_avg": m, "exp_avg_sq": v}
        return {"state": state, "param_groups": self.param_groups}

    def load_state_dict(self, state_dict: dict[str, Any]) -> None:
        """Restore a state dict of this class or of `torch.optim.Adam` over the same parameters.

        Raises ValueError when it does not fit: another parameter count or shape, several groups, weight
        decay or AMSGrad (which this class does not implement), or parameters at different step counts.
        """
        groups = state_dict["param_groups"]
        if len(groups) != 1 or len(groups[0]["params"]) != len(self.params):
            raise ValueError(f"Adam state has {len(groups)} group(s); this optimiser has one of {len(self.params)}")
        group = groups[0]
        if group.get("weight_decay", 0) or group.get("amsgrad", False) or group.get("maximize", False):
            raise ValueError("Adam state uses weight decay, AMSGrad or maximize, which FlatAdam does not implement")
        state = {int(k): v for k, v in state_dict["state"].items()}
        if state and sorted(state) != list(range(len(self.params))):
            raise ValueError(f"Adam state covers parameters {sorted(state)}, expected all {len(self.params)}")
        steps = {float(torch.as_tensor(s["step"])) for s in state.values()}
        if len(steps) > 1:
            raise ValueError(f"Adam state has parameters at different step counts {sorted(steps)}")
        with torch.no_grad():
            for buffer, key in ((self.exp_avg, "exp_avg"), (self.exp_avg_sq, "exp_avg_sq")):
                for i, view in enumerate(views_like(buffer, self.params)):
                    saved = state[i][key] if state else None
                    if saved is not None and tuple(saved.shape) != tuple(view.shape):
                        raise ValueError(f"Adam state {key} of parameter {i} has shape {tuple(saved.shape)}, "
                                         f"expected {tuple(view.shape)}")  # fmt: skip
                    view.copy_(saved) if saved is not None else view.zero_()
            self.steps = int(steps.pop()) if steps else 0
            self.state_step.fill_(float(self.steps))
        self.lr, self.eps = float(group["lr"]), float(group["eps"])
        self.betas = (float(group["betas"][0]), float(group["betas"][1]))


def adam(params: Iterable[torch.nn.Parameter], lr: float, device: str) -> FlatAdam:
    """The learners' Adam: `FlatAdam` over `params`, which already live on `device` (flattening pins them)."""
    del device  # the buffers are made where the parameters are
    return FlatAdam(params, lr)


__all__ = ["DEFAULT_BETAS", "DEFAULT_EPS", "FlatAdam", "adam", "flatten_parameters", "lerp_flat_", "views_like"]
