"""Critic import from rsl_rl-shaped checkpoints (legged_gym, rsl_rl 2.x, Isaac Lab), TorchScript and safetensors."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from torch import nn

from travdata.errors import EstimatorError
from travdata.label.critic_import import RSL_RL_NORMALIZER_EPS, load_critic


class EmpiricalNorm(nn.Module):
    """The buffers rsl_rl's EmpiricalNormalization registers, with its forward."""

    def __init__(self, dim: int, seed: int) -> None:
        super().__init__()
        g = torch.Generator().manual_seed(seed)
        self.eps = RSL_RL_NORMALIZER_EPS
        self.register_buffer("_mean", torch.randn(1, dim, generator=g))
        self.register_buffer("_var", torch.rand(1, dim, generator=g) + 0.5)
        self.register_buffer("_std", self._var.sqrt())
        self.register_buffer("count", torch.tensor(1000))

    def forward(self, x):
        return (x - self._mean) / (self._std + self.eps)


class ActorCritic(nn.Module):
    """Shaped like rsl_rl's ActorCritic: `actor` and `critic` Sequentials of Linear + ELU, a `std` parameter."""

    def __init__(self, obs: int = 47, hidden=(64, 32, 16), actions: int = 12, critic_norm: bool = False) -> None:
        super().__init__()

        def mlp(out):
            layers, n_in = [], obs
            for h in hidden:
                layers += [nn.Linear(n_in, h), nn.ELU()]
                n_in = h
            return nn.Sequential(*layers, nn.Linear(n_in, out))

        self.actor = mlp(actions)
        self.critic = mlp(1)
        self.std = nn.Parameter(torch.ones(actions))
        if critic_norm:
            self.critic_obs_normalizer = EmpiricalNorm(obs, seed=3)

    def evaluate(self, x):
        if hasattr(self, "critic_obs_normalizer"):
            x = self.critic_obs_normalizer(x)
        return self.critic(x)


def _ac(critic_norm: bool = False) -> ActorCritic:
    torch.manual_seed(0)
    return ActorCritic(critic_norm=critic_norm).eval()


def _probe() -> torch.Tensor:
    return torch.randn(100, 47, generator=torch.Generator().manual_seed(9)) * 2


def _assert_same(net, reference) -> None:
    x = _probe()
    with torch.no_grad():
        np.testing.assert_allclose(net.eval()(x).numpy(), reference(x).reshape(-1).numpy(), rtol=1e-5, atol=1e-5)


def _save_runner_checkpoint(model: ActorCritic, path, separate_norm: bool = False) -> None:
    """As OnPolicyRunner.save writes it: model, optimizer, iteration and infos."""
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    state = {
        "model_state_dict": model.state_dict(),
        "optimizer_state_dict": opt.state_dict(),
        "iter": 1500,
        "infos": None,
    }
    if separate_norm:  # rsl_rl 2.0-2.2 keep the normaliser next to the model
        norm = state["model_state_dict"]
        state["critic_obs_norm_state_dict"] = {
            k.split(".", 1)[1]: norm.pop(k) for k in list(norm) if k.startswith("critic_obs_normalizer.")
        }
    torch.save(state, path)


@pytest.mark.parametrize(
    ("layout", "critic_norm", "separate"),
    [("legged_gym", False, False), ("isaac_lab_rsl_rl_2_3", True, False), ("rsl_rl_2_0", True, True)],
)
def test_rsl_rl_checkpoint_gives_the_original_values(tmp_path, layout, critic_norm, separate):
    model = _ac(critic_norm)
    path = tmp_path / f"model_{layout}.pt"
    _save_runner_checkpoint(model, path, separate_norm=separate)
    net = load_critic(path)
    assert net.has_normalizer == critic_norm
    _assert_same(net, model.evaluate)


def test_torchscript_critic_gives_the_original_values(tmp_path):
    model = _ac()
    path = tmp_path / "critic.pt"
    torch.jit.save(torch.jit.script(model.critic), str(path))
    _assert_same(load_critic(path), model.critic)


def test_torchscript_with_another_activation_is_refused(tmp_path):
    model = _ac()
    path = tmp_path / "critic.pt"
    torch.jit.save(torch.jit.script(model.critic), str(path))
    with pytest.raises(EstimatorError, match="not a plain tanh MLP"):
        load_critic(path, activation="tanh")


def test_safetensors_critic_gives_the_original_values(tmp_path):
    from safetensors.torch import save_file

    model = _ac()
    path = tmp_path / "critic.safetensors"
    save_file(
        {f"critic.{k}": v.contiguous() for k, v in model.critic.state_dict().items()},
        str(path),
        metadata={"activation": "elu"},
    )
    _assert_same(load_critic(path), model.critic)


def test_checkpoint_needing_unpickling_is_refused(tmp_path):
    path = tmp_path / "model.pt"
    torch.save({"model_state_dict": _ac().state_dict(), "cfg": EmpiricalNorm(3, 0)}, path)
    with pytest.raises(EstimatorError, match="weights_only=True"):
        load_critic(path)


def test_checkpoint_without_critic_layers_says_what_it_found(tmp_path):
    path = tmp_path / "model.pt"
    torch.save({"model_state_dict": _ac().actor.state_dict()}, path)
    with pytest.raises(EstimatorError, match=r"critic\.<i>\.weight"):
        load_critic(path)


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("critic.2.weight", float("nan"), r"critic.layers.1.weight holds 1 non-finite"),
        ("critic.6.bias", float("inf"), r"critic.layers.3.bias holds 1 non-finite"),
        ("critic_obs_normalizer._std", float("nan"), r"critic.normalizer.std holds 1 non-finite"),
    ],
    ids=["nan-weight", "inf-output-bias", "nan-normaliser"],
)
def test_non_finite_critic_values_are_refused_naming_file_and_tensor(tmp_path, key, value, message):
    model = _ac(critic_norm=True)
    state = model.state_dict()
    state[key].view(-1)[0] = value
    path = tmp_path / "model.pt"
    torch.save({"model_state_dict": state}, path)
    with pytest.raises(EstimatorError, match=message) as info:
        load_critic(path)
    assert str(path) in str(info.value)
