"""FlatAdam: the same steps as torch.optim.Adam(fused=True), and state dicts either can load.

Tolerance: both run PyTorch's fused Adam kernel on the same numbers, one over per-parameter tensors and one
over a flat buffer, so after a few steps the parameters agree to atol 1e-7 (float32 rounding of the
vectorised loop's tail at most); a wrong bias correction or beta moves them by 1e-5 and more at lr 1e-3.
"""

from __future__ import annotations

import pytest
import torch
from torch import nn

from travdata.eval.agents.optim import FlatAdam, flatten_parameters, lerp_flat_

ATOL = 1e-7
LR = 1e-3


def net(seed: int = 0) -> nn.Module:
    torch.manual_seed(seed)
    return nn.Sequential(nn.Linear(5, 7), nn.ReLU(), nn.Linear(7, 3))


def loss_of(module: nn.Module, i: int) -> torch.Tensor:
    x = torch.randn(9, 5, generator=torch.Generator().manual_seed(100 + i))
    return module(x).square().mean()


def run(module: nn.Module, opt, first: int, steps: int) -> None:
    for i in range(first, first + steps):
        opt.zero_grad()
        loss_of(module, i).backward()
        opt.step()


def assert_same_params(a: nn.Module, b: nn.Module) -> None:
    for x, y in zip(a.parameters(), b.parameters(), strict=True):
        torch.testing.assert_close(x, y, rtol=0, atol=ATOL)


def test_flattening_keeps_values_and_makes_views_of_one_buffer() -> None:
    module, before = net(), [p.detach().clone() for p in net().parameters()]
    flat = flatten_parameters(list(module.parameters()))
    assert flat.numel() == sum(p.numel() for p in before)
    for p, old in zip(module.parameters(), before, strict=True):
        assert torch.equal(p, old)
        assert p.untyped_storage().data_ptr() == flat.untyped_storage().data_ptr()
    flat.zero_()
    assert all(torch.count_nonzero(p) == 0 for p in module.parameters())


def test_flat_adam_steps_like_torch_fused_adam() -> None:
    mine, theirs = net(), net()
    run(mine, FlatAdam(mine.parameters(), LR), 0, 5)
    run(theirs, torch.optim.Adam(theirs.parameters(), lr=LR, fused=True), 0, 5)
    assert_same_params(mine, theirs)
    assert any((p - q).abs().max() > 1e-4 for p, q in zip(mine.parameters(), net().parameters(), strict=True))


@pytest.mark.parametrize("direction", ["torch_to_flat", "flat_to_torch"])
def test_state_dicts_load_across_implementations(direction: str) -> None:
    """Checkpoints written with torch.optim.Adam resume on FlatAdam, and the other way round."""
    make = {
        "flat": lambda m: FlatAdam(m.parameters(), LR),
        "torch": lambda m: torch.optim.Adam(m.parameters(), lr=LR, fused=True),
    }
    source, target = ("torch", "flat") if direction == "torch_to_flat" else ("flat", "torch")
    first, straight = net(), net()
    first_opt, straight_opt = make[source](first), make[source](straight)
    run(first, first_opt, 0, 3)
    run(straight, straight_opt, 0, 6)
    resumed = net(1)  # other weights: everything must come from the saved state
    resumed.load_state_dict(first.state_dict())
    resumed_opt = make[target](resumed)
    resumed_opt.load_state_dict(first_opt.state_dict())
    run(resumed, resumed_opt, 3, 3)
    assert_same_params(resumed, straight)


def test_loading_a_state_for_other_shapes_is_refused() -> None:
    small, other = net(), nn.Sequential(nn.Linear(5, 8), nn.ReLU(), nn.Linear(8, 3))
    opt = torch.optim.Adam(other.parameters(), lr=LR)
    run(other, opt, 0, 1)
    with pytest.raises(ValueError, match="shape"):
        FlatAdam(small.parameters(), LR).load_state_dict(opt.state_dict())


def test_lerp_flat_is_the_polyak_average() -> None:
    target, online = torch.zeros(4), torch.arange(4.0)
    lerp_flat_(target, online, 0.25)
    torch.testing.assert_close(target, 0.25 * torch.arange(4.0))
