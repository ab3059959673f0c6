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

`import_critic` wraps the critic as V_terrain of an estimator file. A critic with its own input spec (a legged_gym
or Isaac Lab critic, `--input-spec`) has its own value scale, so the V_flat and gains of an estimator made for
another critic (the builtin one) are refused. Its V_flat comes either from an estimator file made for the same
spec, or from the critic itself (`--flat-from nominal`): V_flat(g) = V^c(o_nominal(g)), the critic's value of the
robot walking on flat ground exactly as commanded at its default pose (see `nominal_observation`). o_nominal is
affine in g, so this V_flat is exact: the critic's first layer (and normaliser) folded with that affine map. The
gain a is kept; b, which multiplies sigma (a value-scale quantity), is divided by the ratio of the two critics'
value scales, each measured as the standard deviation of its V_flat over COMMAND_BOX (`rescale_gains`).
"""

from __future__ import annotations

import itertools
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import torch
from safetensors import SafetensorError, safe_open

from travdata.errors import ConfigError, EstimatorError
from travdata.io import features as F
from travdata.io.critic_obs import CriticInputSpec
from travdata.label.compose import Gains
from travdata.label.critic_spec import CriticSpecFile
from travdata.label.estimator_file import BUILTIN_NAMES, EstimatorFile, file_sha256, load_estimator, net_problem
from travdata.label.mc_dropout import plain_forward
from travdata.label.network import ACTIVATIONS, Normalizer, ValueNet, layers_from_state_dict

RSL_RL_NORMALIZER_EPS = 1e-2
"""rsl_rl's EmpiricalNormalization default eps (not saved in checkpoints)."""
FLAT_NOMINAL = "nominal"
"""`--flat-from nominal`: V_flat from the imported critic at the nominal flat-ground observation."""
COMMAND_BOX = ((-1.0, 1.0), (-1.0, 1.0), (-1.0, 1.0))
"""(vx m/s, vy m/s, yaw rate rad/s) ranges over which two V_flat's value scales are compared (legged_gym's
default command ranges); sampled on a 5 x 5 x 5 grid."""
GRAVITY_M_S2 = 9.81
UPRIGHT_XYZW = (0.0, 0.0, 0.0, 1.0)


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


@dataclass(frozen=True)
class ImportedCritic:
    """An estimator made from an imported critic, and what import decided (for the report and provenance)."""

    estimator: EstimatorFile
    notes: dict


def import_critic(
    critic_path: str | Path,
    flat_from: str,
    input_spec: CriticSpecFile | None = None,
    dropout: float = 0.1,
    activation: str | None = None,
    gain_b: float | None = None,
) -> ImportedCritic:
    """An estimator file with the critic in `critic_path` as V_terrain (dropout `dropout` before its output).

    Without `input_spec` the critic must read the input spec of `flat_from` (an estimator file or builtin), whose
    V_flat, gains, T_track and command are reused. With `input_spec` the spec is the critic's own, and:

    * `flat_from` = "nominal": V_flat is built from the critic (`v_flat_from_critic`) and the gains are those of
      the builtin estimator with b rescaled to this critic's value scale (`rescale_gains`);
    * `flat_from` = a file made for the same input spec (e.g. an earlier import of this critic): its V_flat and
      gains are reused as they are;
    * `flat_from` = a builtin, or a file made for another input spec: refused (ConfigError), as its V_flat and
      gains belong to another critic's value scale.

    `gain_b` overrides b in every case. Raises EstimatorError for an unreadable critic or one whose input size
    differs from the spec's.
    """
    critic_path = Path(critic_path)
    net = load_critic(critic_path, activation=activation)
    notes: dict = {"imported_critic": str(critic_path), "critic_sha256": file_sha256(critic_path), "fine_tuned": False}
    if input_spec is None and flat_from == FLAT_NOMINAL:
        raise ConfigError(
            "--flat-from nominal builds V_flat from the critic at its nominal observation, which needs the critic's "
            "input spec: pass --input-spec FILE or a preset (legged_gym-go1)"
        )
    if input_spec is not None and net.input_size != input_spec.spec.size:
        raise EstimatorError(
            f"{critic_path}: the critic reads {net.input_size} inputs but the input spec {input_spec.source} builds "
            f"{input_spec.spec.size}; give the spec the critic was trained with"
        )
    reference = load_estimator("builtin" if flat_from == FLAT_NOMINAL else flat_from).estimator
    if input_spec is None and reference.critic_input is not None and net.input_size != reference.critic_input.size:
        raise EstimatorError(
            f"{critic_path}: the critic reads {net.input_size} inputs but the critic input spec of --flat-from "
            f"{flat_from} builds {reference.critic_input.size}; a critic trained elsewhere reads its own observation: "
            "pass --input-spec FILE or a preset (legged_gym-go1) with --flat-from nominal"
        )
    fields: dict = {}
    if input_spec is not None:
        notes["input_spec"] = {"source": input_spec.source, "name": input_spec.name}
        if flat_from == FLAT_NOMINAL:
            v_flat = v_flat_from_critic(net, input_spec.spec)
            gains, ratio = rescale_gains(reference.gains, reference.v_flat, v_flat)
            notes["v_flat"] = "nominal: V_flat(g) = V^c(o_nominal(g)), exact affine fold of the critic's first layer"
            notes["gains_rule"] = {"from": "builtin", "value_scale_ratio": ratio, "a": gains.a, "b": gains.b}
            fields.update(v_flat=v_flat, gains=gains)
        else:
            if flat_from in BUILTIN_NAMES or reference.critic_input != input_spec.spec:
                raise ConfigError(
                    f"--flat-from {flat_from}: its V_flat and gains were made for a critic reading another input "
                    f"({reference.critic_input.size if reference.critic_input else 0} values, not this critic's "
                    f"{input_spec.spec.size} from {input_spec.source}), whose value scale differs; use "
                    "--flat-from nominal (V_flat from this critic, documented in `travdata estimator import "
                    "--help`) or an estimator file made for the same input spec"
                )
            notes["v_flat"] = f"reused from {flat_from} (same input spec)"
        fields["critic_input"] = input_spec.spec
    notes["flat_from"] = flat_from
    if gain_b is not None:
        fields["gains"] = Gains(fields.get("gains", reference.gains).a, float(gain_b))
        notes["gain_b"] = float(gain_b)
    made = replace(reference, method="value", v_terrain=net.with_dropout(dropout), provenance=notes, **fields)
    return ImportedCritic(made, notes)


def nominal_observation(spec: CriticInputSpec, commands: np.ndarray) -> np.ndarray:
    """Critic inputs (N, D) of a robot walking on flat ground exactly as commanded, for commands (N, 3).

    Feature values: the command `action` and the measured `observation.velocity` both equal g, the gyro reads
    (0, 0, g_yaw), the IMU is upright (orientation (0, 0, 0, 1), acceleration (0, 0, 9.81)), and every other
    feature sits where its blocks read zero before scaling (joints at the default pose the offsets encode, joint
    velocities and last actions zero, gait phase 0). `previous` blocks see the same frame (a steady state).
    """
    g = np.asarray(commands, np.float64).reshape(-1, 3)
    n = len(g)
    widths: dict[str, int] = {}
    names: dict[str, list[str]] = {}
    for entry in spec.entries:
        if not entry.feature:
            continue
        if entry.by_name:
            have = names.setdefault(entry.feature, [])
            have += [str(s) for s in entry.select if s not in have]
            widths[entry.feature] = max(widths.get(entry.feature, 0), len(have))
        else:
            widths[entry.feature] = max(widths.get(entry.feature, 0), entry.min_raw_width)
    bound = spec.bind({f: names.get(f) for f in widths})
    known = {
        F.ACTION: g,
        F.VELOCITY: g,
        F.IMU_ANGULAR_VELOCITY: np.column_stack([np.zeros(n), np.zeros(n), g[:, 2]]),
        F.IMU_ORIENTATION: np.tile(UPRIGHT_XYZW, (n, 1)),
        F.IMU_LINEAR_ACCELERATION: np.tile((0.0, 0.0, GRAVITY_M_S2), (n, 1)),
    }
    columns: dict[str, np.ndarray] = {}
    for feature, width in widths.items():
        if feature in known:
            col = known[feature]
            columns[feature] = np.pad(col, ((0, 0), (0, max(0, width - col.shape[1]))))
            continue
        col = np.zeros((n, width))
        for entry in bound.entries:
            if entry.feature == feature and entry.transform == "identity" and entry.offset:
                idx = list(entry.select) if entry.select else list(range(entry.size))
                col[:, idx] = -np.broadcast_to(np.asarray(entry.offset), (entry.size,))
            elif entry.feature == feature and entry.transform == "projected_gravity":
                idx = list(entry.select) if entry.select else [0, 1, 2, 3]
                col[:, idx] = UPRIGHT_XYZW
        columns[feature] = col
    # two frames per command, each pair its own episode, so `previous` blocks read the same values (steady state)
    doubled = {k: np.repeat(v, 2, axis=0) for k, v in columns.items()}
    episode = np.repeat(np.arange(n), 2)
    return bound.build(doubled, episode)[1::2].astype(np.float64)


def v_flat_from_critic(critic: ValueNet, spec: CriticInputSpec) -> ValueNet:
    """V_flat(g) = critic(o_nominal(g)) as a 3-input ValueNet (no dropout, no normaliser), exact.

    o_nominal(g) = A g + c (checked on random commands; a clip reached inside COMMAND_BOX breaks it and is
    refused), so the critic's normaliser and first layer fold into one Linear(3, H): W1 D A and W1 D (c - mean)
    + b1, with D = diag(1 / (std + eps)).
    """
    c = nominal_observation(spec, np.zeros((1, 3)))[0]
    a = nominal_observation(spec, np.eye(3)) - c  # (3, D): row j = A e_j
    probe = np.random.default_rng(0).uniform([lo for lo, _ in COMMAND_BOX], [hi for _, hi in COMMAND_BOX], (64, 3))
    if not np.allclose(nominal_observation(spec, probe), probe @ a + c, atol=1e-5, rtol=1e-5):
        raise EstimatorError(
            "the nominal critic input is not affine in the command (a clip reached inside the command box?); "
            "V_flat cannot be derived from the critic: pass --flat-from FILE fitted for this critic"
        )
    layers = critic.linear_layers()
    w1, b1 = (t.double().numpy() for t in layers[0])
    norm = critic.normalizer()
    mean = np.zeros_like(c) if norm is None else norm.mean.double().numpy()
    inv = np.ones_like(c) if norm is None else 1.0 / (norm.std.double().numpy() + norm.eps)
    w = (w1 * inv) @ a.T
    b = (w1 * inv) @ (c - mean) + b1
    first = (torch.from_numpy(w.astype(np.float32)), torch.from_numpy(b.astype(np.float32)))
    return ValueNet([first, *layers[1:]], critic.activation, 0.0, None)


def value_scale(v_flat: ValueNet) -> float:
    """Standard deviation of V_flat over a 5 x 5 x 5 grid of COMMAND_BOX: a critic's value scale."""
    axes = [np.linspace(lo, hi, 5) for lo, hi in COMMAND_BOX]
    grid = np.array(list(itertools.product(*axes)), np.float32)
    return float(np.std(plain_forward(v_flat, grid)))


def rescale_gains(gains: Gains, ref_v_flat: ValueNet, new_v_flat: ValueNet) -> tuple[Gains, float]:
    """(a, b * scale_ref / scale_new) and the ratio scale_new / scale_ref (see value_scale).

    sigma is a spread of values, so it grows with the critic's value scale; b multiplies sigma in
    w1 = clip(a - b sigma, 0, 1) and is divided by the same factor, a (dimensionless) is kept.
    """
    ref, new = value_scale(ref_v_flat), value_scale(new_v_flat)
    if not (np.isfinite(new) and new > 1e-9 * max(ref, 1.0)):
        raise EstimatorError(
            f"the imported critic's V_flat is flat over the command box (spread {new:.3g}), so its value scale "
            "cannot be measured; pass --gain-b"
        )
    ratio = new / ref
    return Gains(gains.a, gains.b / ratio), ratio


__all__ = [
    "COMMAND_BOX",
    "FLAT_NOMINAL",
    "RSL_RL_NORMALIZER_EPS",
    "ImportedCritic",
    "critic_from_state_dict",
    "import_critic",
    "load_critic",
    "nominal_observation",
    "rescale_gains",
    "v_flat_from_critic",
    "value_scale",
]
