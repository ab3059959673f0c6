"""Frozen image encoders (phi_depth, phi_rgb of the paper): small CNNs stored as safetensors artifacts.

No pretrained weights can be downloaded, so travdata trains its own: the colour encoder self-supervised as
the encoder half of a convolutional autoencoder on the dataset's frames (`train_colour_encoder`), the depth
encoder as the image branch of the depth-only planner (`ConvEncoder` with modality "depth", trained with
its policy and then frozen). `FrozenEncoder` embeds frames one by one (a history stack is the concatenation
of per-frame embeddings) and remembers recent frames; a dataset's frames are embedded once, by
travdata.eval.planner.embed_dataset.
"""

from __future__ import annotations

import hashlib
import json
from collections import OrderedDict
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import torch
from safetensors import SafetensorError, safe_open
from safetensors.torch import load_file, save_file
from torch import nn
from torch.nn import functional as F

from travdata.errors import CheckpointError, ConfigError, FeatureSpecError

ARTIFACT_KIND = "travdata.encoder/1"
"""Tag stored in an encoder artifact's safetensors metadata."""


@dataclass(frozen=True)
class EncoderSpec:
    """Architecture and input convention of one encoder; stored inside its artifact."""

    modality: Literal["rgb", "depth"]
    """'rgb': uint8 (H, W, 3) frames; 'depth': float metres (H, W) or (H, W, 1)."""
    image_size: int = 64
    """Frames are resized to image_size x image_size before encoding (a multiple of 8)."""
    embed_dim: int = 32
    """Length of one frame's embedding."""
    channels: tuple[int, ...] = (16, 32, 64)
    """Output channels of the stride-2 convolutions (three of them: 64 px -> 8 px)."""
    max_depth_m: float = 6.0
    """Depth is clipped to [0, max_depth_m] and scaled to [0, 1]; NaN and inf count as max range."""

    def __post_init__(self) -> None:
        if self.modality not in ("rgb", "depth"):
            raise ConfigError(f"EncoderSpec.modality must be 'rgb' or 'depth', got {self.modality!r}")
        factor = 2 ** len(self.channels)
        if self.image_size % factor or self.embed_dim < 1 or self.max_depth_m <= 0:
            raise ConfigError(
                f"EncoderSpec: image_size={self.image_size} must be a multiple of {factor}, embed_dim >= 1, "
                f"max_depth_m > 0 (got {self.embed_dim}, {self.max_depth_m})"
            )

    @property
    def in_channels(self) -> int:
        """Input channels: 3 for colour, 1 for depth."""
        return 3 if self.modality == "rgb" else 1

    @property
    def grid(self) -> int:
        """Spatial size after the convolutions."""
        return self.image_size // 2 ** len(self.channels)


class ConvEncoder(nn.Module):
    """Stride-2 conv stack -> linear -> LayerNorm -> tanh: (N, C, S, S) in [0, 1] -> (N, embed_dim)."""

    def __init__(self, spec: EncoderSpec) -> None:
        super().__init__()
        self.spec = spec
        layers: list[nn.Module] = []
        prev = spec.in_channels
        for ch in spec.channels:
            layers += [nn.Conv2d(prev, ch, kernel_size=4, stride=2, padding=1), nn.ReLU()]
            prev = ch
        self.conv = nn.Sequential(*layers)
        self.head = nn.Sequential(nn.Linear(prev * spec.grid**2, spec.embed_dim), nn.LayerNorm(spec.embed_dim))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Embeddings in (-1, 1), shape (N, embed_dim)."""
        return torch.tanh(self.head(self.conv(x).flatten(1)))


class ConvDecoder(nn.Module):
    """Mirror of ConvEncoder used only to train it: (N, embed_dim) -> (N, C, S, S) in [0, 1]."""

    def __init__(self, spec: EncoderSpec) -> None:
        super().__init__()
        self.spec = spec
        chans = spec.channels[::-1]
        self.fc = nn.Linear(spec.embed_dim, chans[0] * spec.grid**2)
        layers: list[nn.Module] = []
        for i, ch in enumerate(chans):
            out = chans[i + 1] if i + 1 < len(chans) else spec.in_channels
            layers.append(nn.ConvTranspose2d(ch, out, kernel_size=4, stride=2, padding=1))
            if i + 1 < len(chans):
                layers.append(nn.ReLU())
        self.deconv = nn.Sequential(*layers)

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        """Reconstructed images."""
        x = self.fc(z).view(z.shape[0], self.spec.channels[-1], self.spec.grid, self.spec.grid)
        return torch.sigmoid(self.deconv(x))


def to_input(frames: np.ndarray, spec: EncoderSpec) -> torch.Tensor:
    """Frames (N, H, W, 3) uint8 or depth (N, H, W[, 1]) metres -> (N, C, S, S) float32 in [0, 1]."""
    arr = np.asarray(frames)
    if spec.modality == "rgb":
        if arr.ndim != 4 or arr.shape[-1] != 3:
            raise FeatureSpecError(f"colour frames must be (N, H, W, 3), got {arr.shape}")
        x = torch.from_numpy(arr.astype(np.float32) / 255.0).permute(0, 3, 1, 2)
    else:
        if arr.ndim == 4 and arr.shape[-1] == 1:
            arr = arr[..., 0]
        if arr.ndim != 3:
            raise FeatureSpecError(f"depth frames must be (N, H, W) or (N, H, W, 1) metres, got {arr.shape}")
        depth = np.nan_to_num(arr.astype(np.float32), nan=spec.max_depth_m, posinf=spec.max_depth_m)
        x = torch.from_numpy(np.clip(depth, 0.0, spec.max_depth_m) / spec.max_depth_m)[:, None]
    if x.shape[-2:] != (spec.image_size, spec.image_size):
        x = F.interpolate(x, size=(spec.image_size, spec.image_size), mode="area")
    return x.contiguous()


@dataclass(frozen=True)
class AutoencoderConfig:
    """Self-supervised training of the colour encoder (reconstruction MSE)."""

    steps: int = 2000
    """Adam steps (on 64 px frames a few thousand frames need about this many; tests use fewer)."""
    batch_size: int = 64
    """Frames per step, drawn uniformly with replacement."""
    lr: float = 1e-3
    """Adam learning rate."""
    seed: int = 0
    """Seed of initialisation and batch draws."""


def train_colour_encoder(
    frames: np.ndarray, spec: EncoderSpec, config: AutoencoderConfig | None = None
) -> tuple[ConvEncoder, list[float]]:
    """Train an autoencoder on colour frames (N, H, W, 3) uint8; returns the encoder and per-step losses."""
    config = config or AutoencoderConfig()
    if spec.modality != "rgb":
        raise ConfigError("train_colour_encoder needs an EncoderSpec with modality 'rgb'")
    data = to_input(frames, spec)
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(config.seed)
        encoder, decoder = ConvEncoder(spec), ConvDecoder(spec)
    opt = torch.optim.Adam([*encoder.parameters(), *decoder.parameters()], lr=config.lr)
    gen = torch.Generator().manual_seed(config.seed)
    losses = []
    for _ in range(config.steps):
        batch = data[torch.randint(0, len(data), (config.batch_size,), generator=gen)]
        loss = F.mse_loss(decoder(encoder(batch)), batch)
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    return encoder.eval(), losses


class FrozenEncoder:
    """A trained ConvEncoder with gradients off; satisfies travdata.sim's FrameEncoder protocol.

    `embed` maps N frames to (N, embed_dim); calling it on a history stack (k, H, W[, 3]) returns the
    k per-frame embeddings concatenated, (k * embed_dim,). The last `memory` frames' embeddings are kept
    (keyed by a digest of the frame's bytes), so a sliding history encodes each new frame once.
    """

    def __init__(self, module: ConvEncoder, memory: int = 64) -> None:
        self.module = module.eval().requires_grad_(False)
        self.spec = module.spec
        self.memory = memory
        self._recent: OrderedDict[bytes, np.ndarray] = OrderedDict()
        h = hashlib.sha256(json.dumps(asdict(self.spec), sort_keys=True).encode())
        for name, value in sorted(module.state_dict().items()):
            h.update(name.encode())
            h.update(value.detach().cpu().numpy().tobytes())
        self.digest = h.hexdigest()
        """SHA-256 of the spec and the weights: the identity of this encoder in caches and configs."""

    @torch.no_grad()
    def embed(self, frames: np.ndarray, batch_size: int = 256) -> np.ndarray:
        """Per-frame embeddings (N, embed_dim) float32 of N frames."""
        if len(frames) == 0:
            return np.zeros((0, self.spec.embed_dim), np.float32)
        out = [self.module(to_input(frames[i : i + batch_size], self.spec)) for i in range(0, len(frames), batch_size)]
        return torch.cat(out).numpy().astype(np.float32)

    def output_shape(self, input_shape: tuple[int, ...]) -> tuple[int, ...]:
        """Shape of `__call__`'s result for a stack of shape `input_shape` (k frames first)."""
        return (input_shape[0] * self.spec.embed_dim,)

    def __call__(self, frames: np.ndarray) -> np.ndarray:
        """Concatenated embeddings (k * embed_dim,) of a stack of k frames, oldest first."""
        keys = [hashlib.blake2b(np.ascontiguousarray(f).tobytes(), digest_size=16).digest() for f in frames]
        todo = [i for i, k in enumerate(keys) if k not in self._recent]
        if todo:
            for i, emb in zip(todo, self.embed(np.asarray(frames)[todo]), strict=True):
                self._recent[keys[i]] = emb
        for k in keys:
            self._recent.move_to_end(k)
        while len(self._recent) > max(self.memory, len(keys)):
            self._recent.popitem(last=False)
        return np.concatenate([self._recent[k] for k in keys])


def save_encoder(path: Path, module: ConvEncoder) -> str:
    """Write the encoder's weights and spec to a safetensors file; returns its digest."""
    meta = {"kind": ARTIFACT_KIND, "spec": json.dumps(asdict(module.spec))}
    tensors = {k: v.detach().contiguous().cpu() for k, v in module.state_dict().items()}
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    save_file(tensors, str(path), metadata=meta)
    return FrozenEncoder(module).digest


def load_encoder(path: Path) -> FrozenEncoder:
    """Read an artifact written by `save_encoder` (safetensors: loading runs no code)."""
    try:
        with safe_open(str(path), framework="pt") as f:
            meta = f.metadata() or {}
        tensors = load_file(str(path))
    except (OSError, SafetensorError) as err:
        raise CheckpointError(f"{path}: cannot read an encoder artifact ({err})") from err
    if meta.get("kind") != ARTIFACT_KIND:
        raise CheckpointError(f"{path}: not a travdata encoder (metadata kind {meta.get('kind')!r})")
    try:
        raw = json.loads(meta["spec"])
        raw["channels"] = tuple(raw["channels"])
        spec = EncoderSpec(**raw)
        module = ConvEncoder(spec)
        module.load_state_dict(tensors, strict=True)
    except (KeyError, TypeError, ValueError, RuntimeError, json.JSONDecodeError) as err:
        raise CheckpointError(f"{path}: encoder spec or weights do not fit ({err}); re-export it") from err
    return FrozenEncoder(module)


class ImageStateEncoder(nn.Module):
    """Trainable observation trunk for a planner that sees images: flat obs -> [k conv embeddings, state].

    The flat observation (B, k * S * S * C + state_dim) is the k-frame history already passed through
    `to_input` (values in [0, 1]) and flattened, followed by the state vector. The depth-only planner
    trains this inside SACLearner (critic gradients reach the CNN; the actor sees detached features, as in
    DrQ), after which `save_encoder(path, trunk.conv)` stores the frozen phi_depth artifact.
    """

    def __init__(self, spec: EncoderSpec, history: int, state_dim: int) -> None:
        super().__init__()
        self.spec, self.history, self.state_dim = spec, history, state_dim
        self.conv = ConvEncoder(spec)
        self.image_values = history * spec.in_channels * spec.image_size**2
        self.out_dim = history * spec.embed_dim + state_dim
        """Length of the feature vector the actor and critics see."""

    @property
    def obs_dim(self) -> int:
        """Length of the flat observation this trunk expects."""
        return self.image_values + self.state_dim

    def flatten(self, frames: np.ndarray, state: np.ndarray) -> np.ndarray:
        """Build the flat observation from one history stack (k, H, W[, 3]) and a state vector."""
        images = to_input(frames, self.spec).numpy().reshape(-1)
        return np.concatenate([images, np.asarray(state, np.float32)]).astype(np.float32)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        """Features (B, out_dim) from flat observations (B, obs_dim)."""
        s, c = self.spec.image_size, self.spec.in_channels
        images = obs[:, : self.image_values].reshape(-1, c, s, s)
        emb = self.conv(images).reshape(obs.shape[0], self.history * self.spec.embed_dim)
        return torch.cat([emb, obs[:, self.image_values :]], dim=1)

    def describe(self) -> dict:
        """JSON-ready constructor arguments (stored in learner checkpoints)."""
        return {"spec": asdict(self.spec), "history": self.history, "state_dim": self.state_dim}

    @classmethod
    def from_description(cls, data: dict) -> ImageStateEncoder:
        """Inverse of `describe`."""
        spec = dict(data["spec"])
        spec["channels"] = tuple(spec["channels"])
        return cls(EncoderSpec(**spec), int(data["history"]), int(data["state_dim"]))


__all__ = [
    "ARTIFACT_KIND",
    "AutoencoderConfig",
    "ConvDecoder",
    "ConvEncoder",
    "EncoderSpec",
    "FrozenEncoder",
    "ImageStateEncoder",
    "load_encoder",
    "save_encoder",
    "to_input",
]
