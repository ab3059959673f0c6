"""Import a locomotion critic V^c from where it was trained: rsl_rl checkpoints, TorchScript, safetensors.

Supported layouts (the critic must be an MLP of Linear layers with one activation):

* rsl_rl / legged_gym / Isaac Lab ``model_*.pt``: a dict with ``model_state_dict`` holding ``critic.<i>.weight``
  and ``critic.<i>.bias`` (nn.Sequential indices, activations in between). The critic's observation normaliser is
  read where present: ``critic_obs_normalizer._mean/_std`` inside ``model_state_dict`` (rsl_rl >= 2.3, Isaac Lab)
  or a top-level ``critic_obs_norm_state_dict`` (rsl_rl 2.0-2.2); it applies (x - mean) / (std + eps) with
  rsl_rl's eps = 0.01. Newer rsl_rl files with ``critic_state_dict`` (``mlp.<i>.*``, ``obs_normalizer.*``) work
  too. Loaded with ``torch.load(weights_only=True)``, so nothing is unpickled.
* TorchScript (``torch.jit.save``) of the critic Sequential, or of a module with a ``critic`` attribute; the
  import checks that the rebuilt MLP reproduces the scripted module's outputs and refuses it otherwise.
* safetensors with ``critic.<i>.*`` (or ``<i>.*``) tensors, e.g. travdata's simulated critic; the metadata key
  ``activation`` is used when present.

The activation is not stored in rsl_rl checkpoints; legged_gym's default (elu) is assumed unless told otherwise.
"""

from __future__ import annotations

import zipfile
from collections.abc import Mapping
from pathlib import Path

import torch

from travdata.errors import EstimatorError
from travdata.label.estimator_file import net_problem
from travdata.label.network import ACTIVATIONS, Normalizer, ValueNet, layers_from_state_dict

RSL_RL_NORMALIZER_EPS = 1e-2
"""rsl_rl's EmpiricalNormalization default eps (not saved in checkpoints)."""


def load_critic(
    path: str | Path,
    activation: str | None = None,
    normalizer_eps: float = RSL_RL_NORMALIZER_EPS,
) -> ValueNet:
    """The critic in `path` as a ValueNet (no dropout), whatever its format.

    Raises EstimatorError naming the file when it cannot be read, holds no critic, or holds a NaN or infinite
    weight, bias or normalisation constant.

    Args:
        path: rsl_rl ``.pt`` checkpoint, TorchScript file, or ``.safetensors``.
        activation: hidden activation; None means the file's own (safetensors metadata) or elu.
        normalizer_eps: eps of the observation normaliser, where the checkpoint has one.
    """
    path = Path(path)
    if not path.is_file():
        raise EstimatorError(f"critic file {path} does not exist")
    if activation is not None and activation not in ACTIVATIONS:
        raise EstimatorError(f"unknown activation {activation!r}; expected one of {ACTIVATIONS}")
    if path.suffix == ".safetensors":
        net = _from_safetensors(path, activation, normalizer_eps)
    elif _is_torchscript(path):
        net = _from_torchscript(path, activation or "elu")
    else:
        net = _from_checkpoint(path, activation or "elu", normalizer_eps)
    problem = net_problem(net, "critic")
    if problem:
        raise EstimatorError(
            f"{path}: {problem} (layers counted over the critic's Linear layers from 0); a critic with non-finite "
            "weights or normalisation constants cannot be used"
        )
    return net


def critic_from_state_dict(
    state: Mapping[str, torch.Tensor],
    prefix: str = "critic.",
    activation: str = "elu",
    normalizer: Normalizer | None = None,
) -> ValueNet:
    """A ValueNet from a flat state dict with Sequential layers `<prefix><i>.weight|bias`."""
    return ValueNet(layers_from_state_dict(state, prefix), activation, 0.0, normalizer)


def _from_checkpoint(path: Path, activation: str, eps: float) -> ValueNet:
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many types (UnpicklingError, RuntimeError, EOFError)
        raise EstimatorError(
            f"{path} could not be loaded with torch.load(weights_only=True); is it an rsl_rl checkpoint "
            "(a dict of tensors)? Objects that need unpickling are refused on purpose"
        ) from exc
    if not isinstance(ckpt, Mapping):
        raise EstimatorError(f"{path}: expected a checkpoint dict, found {type(ckpt).__name__}")
    if "model_state_dict" in ckpt:
        state = ckpt["model_state_dict"]
        norm = _normalizer(state, "critic_obs_normalizer.", eps)
        if norm is None and isinstance(ckpt.get("critic_obs_norm_state_dict"), Mapping):
            norm = _normalizer(ckpt["critic_obs_norm_state_dict"], "", eps)
        return critic_from_state_dict(state, "critic.", activation, norm)
    if "critic_state_dict" in ckpt:
        state = ckpt["critic_state_dict"]
        prefix = "mlp." if any(k.startswith("mlp.") for k in state) else ""
        return critic_from_state_dict(state, prefix, activation, _normalizer(state, "obs_normalizer.", eps))
    if any(str(k).startswith("critic.") for k in ckpt):
        return critic_from_state_dict(ckpt, "critic.", activation, _normalizer(ckpt, "critic_obs_normalizer.", eps))
    raise EstimatorError(
        f"{path}: no critic found; expected 'model_state_dict' with 'critic.<i>.weight' layers (legged_gym, "
        f"rsl_rl, Isaac Lab), found keys {sorted(map(str, ckpt))[:10]}"
    )


def _from_safetensors(path: Path, activation: str | None, eps: float) -> ValueNet:
    from safetensors import SafetensorError, safe_open

    try:
        with safe_open(str(path), framework="pt") as handle:
            meta = handle.metadata() or {}
            state = {k: handle.get_tensor(k) for k in handle.keys()}  # noqa: SIM118
    except (SafetensorError, OSError) as exc:
        raise EstimatorError(f"{path} is not a readable safetensors file") from exc
    act = activation or meta.get("activation", "elu")
    if act not in ACTIVATIONS:
        raise EstimatorError(f"{path}: metadata names activation {act!r}; expected one of {ACTIVATIONS}")
    prefix = "critic." if any(k.startswith("critic.") for k in state) else ""
    norm = _normalizer(state, "critic_obs_normalizer.", eps) or _normalizer(state, "normalizer.", eps)
    if "normalizer_eps" in meta and norm is not None:
        norm = Normalizer(norm.mean, norm.std, float(meta["normalizer_eps"]))
    return critic_from_state_dict(state, prefix, act, norm)


def _from_torchscript(path: Path, activation: str) -> ValueNet:
    try:
        module = torch.jit.load(str(path), map_location="cpu")
    except RuntimeError as exc:
        raise EstimatorError(f"{path} looks like TorchScript but torch.jit.load failed") from exc
    target = module.critic if hasattr(module, "critic") else module
    state = dict(target.state_dict())
    prefix = "critic." if any(k.startswith("critic.") for k in state) else ""
    net = critic_from_state_dict(state, prefix, activation)
    probe = torch.randn(64, net.input_size, generator=torch.Generator().manual_seed(0))
    with torch.no_grad():
        expected = target(probe).reshape(-1)
        got = net.eval()(probe)
    if not torch.allclose(expected, got, atol=1e-4, rtol=1e-4):
        raise EstimatorError(
            f"{path}: the scripted module is not a plain {activation} MLP (rebuilt outputs differ by up to "
            f"{(expected - got).abs().max().item():.3g}); pass the right --activation or export the critic Sequential"
        )
    return net


def _normalizer(state: Mapping, prefix: str, eps: float) -> Normalizer | None:
    mean, std = state.get(f"{prefix}_mean"), state.get(f"{prefix}_std")
    if mean is None and f"{prefix}mean" in state:
        mean, std = state.get(f"{prefix}mean"), state.get(f"{prefix}std")
    if mean is None:
        return None
    if std is None:
        var = state.get(f"{prefix}_var")
        if var is None:
            raise EstimatorError(f"normaliser {prefix!r} has a mean but neither std nor var")
        std = var.sqrt()
    return Normalizer(mean.reshape(-1).float(), std.reshape(-1).float(), eps)


def _is_torchscript(path: Path) -> bool:
    if not zipfile.is_zipfile(path):
        return False
    with zipfile.ZipFile(path) as archive:
        return any("/code/" in name for name in archive.namelist())


__all__ = ["RSL_RL_NORMALIZER_EPS", "critic_from_state_dict", "load_critic"]
