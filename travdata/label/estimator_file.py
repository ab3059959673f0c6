"""The estimator file: safetensors weights plus a JSON header (schemas/estimator.schema.json).

One file holds everything `travdata relabel rewards` needs: V_flat, V_terrain (with its dropout rate and where the
dropout sits), the critic's input spec, the command feature V_flat reads, the gains a and b, the number of passes
n and the inference mode, the T_track definition, and, for the SysID baseline, the friction regressor. The
header lives in the safetensors metadata under the key ``travdata_estimator``; loading never unpickles.

Tensor names: ``v_terrain.layers.<i>.weight|bias`` (i = 0 .. L-1, the last being the output layer),
``v_terrain.normalizer.mean|std``, ``v_flat.layers.<i>.weight|bias``, ``sysid.*``.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib.resources import files
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from safetensors import SafetensorError, safe_open
from safetensors.numpy import save_file

from travdata.errors import ConfigError, EstimatorError
from travdata.io import features as F
from travdata.io.critic_obs import CriticInputSpec
from travdata.label.compose import Gains, TrackSpec
from travdata.label.sysid import SysIdModel
from travdata.schemas import validate

if TYPE_CHECKING:  # torch stays out of this module until a network is actually loaded
    from travdata.label.network import ValueNet

FORMAT = "travdata.estimator"
FORMAT_VERSION = 1
HEADER_KEY = "travdata_estimator"
"""safetensors metadata key holding the JSON header."""
METHODS = ("value", "tracking", "sysid")
"""value: the paper's estimator; tracking: T = T_track only; sysid: T from identified friction."""
INFERENCE_MODES = ("naive", "trunk_once", "trunk_shared", "closed_form")
"""MC-dropout inference modes (see travdata.label.mc_dropout)."""
BUILTIN = "builtin"
"""The name `--estimator builtin` resolves: the estimator shipped for the simulated robot."""
BUILTIN_FILE = "estimator.safetensors"
BUILTIN_FILES = {"value": BUILTIN_FILE, "sysid": "sysid.safetensors", "tracking": "tracking.safetensors"}
"""Shipped estimators under travdata/label/assets, by method."""
BUILTIN_NAMES = ("builtin", "builtin:value", "builtin:sysid", "builtin:tracking")
MIN_PASSES = 2
MAX_PASSES = 100_000
"""Range of the MC-dropout passes n (the paper uses 20): at least 2 for a standard deviation; at 10^5 the
sampling error of sigma (about sigma / sqrt(2n)) is 0.2 % of sigma, and the run time grows linearly with n (the
inference mode closed_form gives the n -> infinity limit at the cost of one pass)."""
MAX_COST_WINDOW_S = 10.0
"""Longest T window a file may ask for (a window of seconds would blur pools into their surroundings)."""
MAX_SEED = 2**63 - 1
"""Largest seed of the dropout masks (torch.manual_seed takes 64-bit seeds; JSON readers agree up to 2^63)."""


@dataclass(frozen=True)
class EstimatorFile:
    """A loaded (or about to be saved) estimator. `v_flat`/`v_terrain` are ValueNets (torch) for "value"."""

    method: str
    track: TrackSpec = field(default_factory=TrackSpec)
    critic_input: CriticInputSpec | None = None
    command_feature: str = F.ACTION
    """The feature V_flat(g) reads as its command g (3 values: vx, vy, yaw rate)."""
    v_flat: ValueNet | None = None
    v_terrain: ValueNet | None = None
    gains: Gains = field(default_factory=Gains)
    passes: int = 20
    inference: str = "trunk_once"
    seed: int = 0
    """Seed of the dropout masks, so a relabel is reproducible."""
    sysid: SysIdModel | None = None
    provenance: dict = field(default_factory=dict)
    """Free-form record of how the file was made (fit metrics, source checkpoint, ...)."""
    cost_window_s: float = 0.0
    """T is the causal mean of the per-frame T over this many seconds of frames (one gait period removes the
    gait-phase error of a one-frame critic, `travdata.label.cost_window`); 0: per frame, as the paper writes it."""

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise EstimatorError(f"unknown estimator method {self.method!r}; expected one of {METHODS}")
        if self.inference not in INFERENCE_MODES:
            raise EstimatorError(f"unknown inference mode {self.inference!r}; expected one of {INFERENCE_MODES}")
        check_passes(self.passes, "passes")
        check_cost_window(self.cost_window_s, "cost_window_s")
        if not isinstance(self.seed, int) or isinstance(self.seed, bool) or not 0 <= self.seed <= MAX_SEED:
            raise EstimatorError(f"seed must be an integer in [0, 2^63 - 1], got {self.seed!r}")
        if not (math.isfinite(self.gains.a) and math.isfinite(self.gains.b)):
            raise EstimatorError(
                f"gains a and b must be finite, got a={self.gains.a}, b={self.gains.b} (w1 = clip(a - b sigma, 0, 1))"
            )
        for name, net in (("v_terrain", self.v_terrain), ("v_flat", self.v_flat)):
            problem = net_problem(net, name) if net is not None else None
            if problem:
                raise EstimatorError(problem)
        if self.method in ("value", "sysid") and self.critic_input is None:
            raise EstimatorError(f"a {self.method!r} estimator needs a critic input spec")
        if self.method == "value":
            if self.v_flat is None or self.v_terrain is None:
                raise EstimatorError("a 'value' estimator needs both V_flat and V_terrain")
            if self.v_terrain.input_size != self.critic_input.size:
                raise EstimatorError(
                    f"V_terrain expects {self.v_terrain.input_size} inputs but the critic input spec builds "
                    f"{self.critic_input.size}; give the critic's own input spec (`travdata estimator import "
                    "--input-spec FILE`, or a preset such as legged_gym-go1)"
                )
            if self.v_flat.input_size != 3:
                raise EstimatorError(
                    f"V_flat must read a 3-value command, its first layer expects {self.v_flat.input_size}"
                )
        if self.method == "sysid" and self.sysid is None:
            raise EstimatorError("a 'sysid' estimator needs a fitted SysID model")

    def header(self) -> dict:
        """The JSON header (validated against schemas/estimator.schema.json)."""
        head: dict = {
            "format": FORMAT,
            "format_version": FORMAT_VERSION,
            "method": self.method,
            "t_track": self.track.to_dict(),
            "gains": {"a": self.gains.a, "b": self.gains.b},
            "passes": self.passes,
            "inference": self.inference,
            "uncertainty": "std",
            "seed": self.seed,
            "cost_window_s": float(self.cost_window_s),
            "command": {"feature": self.command_feature, "size": 3},
            "provenance": self.provenance,
        }
        if self.critic_input is not None:
            head["critic_input"] = self.critic_input.to_list()
        if self.v_terrain is not None:
            head["v_terrain"] = _net_header(self.v_terrain, with_dropout=True)
        if self.v_flat is not None:
            head["v_flat"] = _net_header(self.v_flat, with_dropout=False)
        if self.sysid is not None:
            head["sysid"] = self.sysid.header()
        return head

    def save(self, path: str | Path) -> str:
        """Write the file (temporary name, then rename) and return its sha256."""
        head = self.header()
        validate(head, "estimator", f"estimator header for {path}")
        tensors: dict[str, np.ndarray] = {}
        for name, net in (("v_terrain", self.v_terrain), ("v_flat", self.v_flat)):
            if net is None:
                continue
            for i, (w, b) in enumerate(net.linear_layers()):
                tensors[f"{name}.layers.{i}.weight"] = w.numpy().astype(np.float32)
                tensors[f"{name}.layers.{i}.bias"] = b.numpy().astype(np.float32)
            norm = net.normalizer()
            if norm is not None:
                tensors[f"{name}.normalizer.mean"] = norm.mean.numpy().astype(np.float32)
                tensors[f"{name}.normalizer.std"] = norm.std.numpy().astype(np.float32)
        if self.sysid is not None:
            tensors.update(self.sysid.tensors())
        if not tensors:
            tensors["placeholder"] = np.zeros(1, np.float32)  # safetensors files need one tensor
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)  # like every travdata writer: missing parents are created
        tmp = path.with_name(f".{path.name}.tmp")
        try:
            save_file(tensors, str(tmp), metadata={HEADER_KEY: json.dumps(head, sort_keys=True)})
            tmp.replace(path)
        finally:
            tmp.unlink(missing_ok=True)
        return file_sha256(path)


@dataclass(frozen=True)
class LoadedEstimator:
    """An estimator with where it came from: resolved path and sha256 of the file's bytes."""

    estimator: EstimatorFile
    path: Path
    sha256: str


def resolve_estimator_path(name: str | Path) -> Path:
    """The file a `--estimator` value names: a path, `builtin` (the paper's estimator for the simulated robot),
    or `builtin:<method>` for a shipped baseline (`builtin:sysid`, `builtin:tracking`; `builtin:value` = builtin).
    """
    text = str(name)
    if text == BUILTIN or text.startswith(f"{BUILTIN}:"):
        method = text.partition(":")[2] or "value"
        if method not in BUILTIN_FILES:
            raise EstimatorError(f"unknown built-in estimator {text!r}; choose one of {sorted(BUILTIN_NAMES)}")
        path = Path(str(files("travdata.label").joinpath("assets", BUILTIN_FILES[method])))
        if not path.is_file():
            raise EstimatorError(
                f"no built-in estimator is shipped at {path}; fit one with `travdata estimator fit --out FILE` "
                "and pass --estimator FILE"
            )
        return path
    path = Path(name)
    if not path.is_file():
        raise EstimatorError(f"estimator file {path} does not exist; pass a .safetensors estimator or 'builtin'")
    return path


def load_estimator(name: str | Path) -> LoadedEstimator:
    """Load and validate an estimator file (or `builtin`), without unpickling anything."""
    path = resolve_estimator_path(name)
    try:
        with safe_open(str(path), framework="numpy") as handle:
            meta = handle.metadata() or {}
            tensors = {k: handle.get_tensor(k) for k in handle.keys()}  # noqa: SIM118 (safe_open has no iter)
    except (SafetensorError, OSError) as exc:
        raise EstimatorError(f"{path} is not a readable safetensors file") from exc
    if HEADER_KEY not in meta:
        raise EstimatorError(
            f"{path} has no '{HEADER_KEY}' header: it is not a travdata estimator (a bare critic? "
            "use `travdata estimator import` to wrap it)"
        )
    try:
        head = json.loads(meta[HEADER_KEY])
    except json.JSONDecodeError as exc:
        raise EstimatorError(f"{path}: the estimator header is not valid JSON") from exc
    estimator = estimator_from_parts(head, tensors, where=str(path))
    return LoadedEstimator(estimator, path, file_sha256(path))


def check_passes(passes: object, what: str = "passes") -> int:
    """`passes` as an int in [MIN_PASSES, MAX_PASSES]; EstimatorError saying the range otherwise."""
    if not isinstance(passes, int) or isinstance(passes, bool) or not MIN_PASSES <= passes <= MAX_PASSES:
        raise EstimatorError(
            f"{what} (MC-dropout passes n) must be an integer from {MIN_PASSES} to {MAX_PASSES}, got {passes!r}; "
            "the paper uses 20 (inference closed_form gives the n -> infinity limit)"
        )
    return passes


def check_cost_window(seconds: object, what: str = "cost_window_s") -> float:
    """`seconds` as a float in [0, MAX_COST_WINDOW_S] (the T window); EstimatorError saying the range otherwise."""
    if not (isinstance(seconds, int | float) and math.isfinite(seconds)) or not 0 <= seconds <= MAX_COST_WINDOW_S:
        raise EstimatorError(f"{what} must be seconds in [0, {MAX_COST_WINDOW_S:g}], got {seconds!r}")
    return float(seconds)


def net_problem(net: ValueNet, name: str) -> str | None:
    """What makes `net` unusable (a NaN or infinite weight, bias or normalisation constant), or None.

    Tensors are named as the estimator file stores them (``<name>.layers.<i>.weight``, ``<name>.normalizer.std``).
    """
    arrays = {}
    for i, (w, b) in enumerate(net.linear_layers()):
        arrays[f"{name}.layers.{i}.weight"], arrays[f"{name}.layers.{i}.bias"] = w.numpy(), b.numpy()
    norm = net.normalizer()
    if norm is not None:
        arrays[f"{name}.normalizer.mean"], arrays[f"{name}.normalizer.std"] = norm.mean.numpy(), norm.std.numpy()
        if not (math.isfinite(norm.eps) and norm.eps >= 0):
            return f"{name}: normaliser eps must be finite and >= 0, got {norm.eps}"
    for key, arr in arrays.items():
        problem = _nonfinite(key, arr)
        if problem:
            return problem
    if norm is not None and bool((norm.std.numpy() + norm.eps <= 0).any()):
        return f"{name}.normalizer.std + eps must be > 0 for every input (the normaliser divides by it)"
    return None


def estimator_from_parts(head: Mapping, tensors: Mapping[str, np.ndarray], where: str) -> EstimatorFile:
    """Build an EstimatorFile from a header dict and named arrays, checking the header against the weights.

    Every tensor must be finite; the header's numbers are checked by the schema and by EstimatorFile.
    """
    for key, arr in tensors.items():
        problem = _nonfinite(key, arr)
        if problem:
            raise EstimatorError(f"{where}: {problem}; the file is damaged or was saved from a diverged training run")

    try:
        validate(head, "estimator", f"estimator header of {where}")
    except ConfigError as exc:
        raise EstimatorError(str(exc)) from exc
    if head["format_version"] != FORMAT_VERSION:
        raise EstimatorError(
            f"{where}: estimator format version {head['format_version']} is not supported "
            f"(this travdata reads version {FORMAT_VERSION})"
        )
    spec = CriticInputSpec.from_list(head["critic_input"]) if "critic_input" in head else None
    v_terrain = _net_from_parts("v_terrain", head.get("v_terrain"), tensors, where)
    v_flat = _net_from_parts("v_flat", head.get("v_flat"), tensors, where)
    sysid = SysIdModel.from_parts(head["sysid"], tensors) if "sysid" in head else None
    try:
        return _estimator_file(head, spec, v_flat, v_terrain, sysid)
    except EstimatorError as exc:
        raise EstimatorError(f"{where}: {exc}") from exc


def _estimator_file(head: Mapping, spec, v_flat, v_terrain, sysid) -> EstimatorFile:
    return EstimatorFile(
        method=head["method"],
        track=TrackSpec.from_dict(head["t_track"]),
        critic_input=spec,
        command_feature=head["command"]["feature"],
        v_flat=v_flat,
        v_terrain=v_terrain,
        gains=Gains(float(head["gains"]["a"]), float(head["gains"]["b"])),
        passes=int(head["passes"]),
        inference=head["inference"],
        seed=int(head.get("seed", 0)),
        cost_window_s=float(head.get("cost_window_s", 0.0)),
        sysid=sysid,
        provenance=dict(head.get("provenance", {})),
    )


def file_sha256(path: str | Path) -> str:
    """Hex sha256 of a file's bytes (recorded next to every relabelled dataset)."""
    digest = hashlib.sha256()
    with Path(path).open("rb") as stream:
        for block in iter(lambda: stream.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _nonfinite(key: str, arr) -> str | None:
    values = np.asarray(arr)
    if values.dtype.kind not in "fc":
        return None
    bad = int((~np.isfinite(values)).sum())
    return f"tensor {key} holds {bad} non-finite values (NaN or inf)" if bad else None


def _net_header(net, with_dropout: bool) -> dict:
    layers = [[int(w.shape[1]), int(w.shape[0])] for w, _ in net.linear_layers()]
    out = {"layers": layers, "activation": net.activation, "normalizer": net.has_normalizer}
    if net.has_normalizer:
        out["normalizer_eps"] = net.norm_eps
    if with_dropout:
        out["dropout"] = {"p": net.dropout_p, "position": "before_output", "kind": "inverted"}
    return out


def _net_from_parts(name: str, head: Mapping | None, tensors: Mapping[str, np.ndarray], where: str):
    if head is None:
        return None
    # lazy: torch (~2 s) loads only when an estimator has a network; SysID and tracking estimators never need it
    import torch

    from travdata.label.network import Normalizer, ValueNet

    layers = []
    for i, (n_in, n_out) in enumerate(head["layers"]):
        w_key, b_key = f"{name}.layers.{i}.weight", f"{name}.layers.{i}.bias"
        if w_key not in tensors or b_key not in tensors:
            raise EstimatorError(
                f"{where}: header lists {len(head['layers'])} layers for {name} but {w_key} is missing"
            )
        w, b = tensors[w_key], tensors[b_key]
        if tuple(w.shape) != (n_out, n_in) or tuple(b.shape) != (n_out,):
            raise EstimatorError(
                f"{where}: {w_key} has shape {tuple(w.shape)} / bias {tuple(b.shape)}, the header expects "
                f"({n_out}, {n_in}) / ({n_out},)"
            )
        layers.append((torch.from_numpy(np.array(w, np.float32)), torch.from_numpy(np.array(b, np.float32))))
    extra = [k for k in tensors if k.startswith(f"{name}.layers.") and int(k.split(".")[2]) >= len(layers)]
    if extra:
        raise EstimatorError(f"{where}: {name} has weights the header does not list: {', '.join(sorted(extra))}")
    normalizer = None
    if head.get("normalizer"):
        normalizer = Normalizer(
            torch.from_numpy(np.array(tensors[f"{name}.normalizer.mean"], np.float32)),
            torch.from_numpy(np.array(tensors[f"{name}.normalizer.std"], np.float32)),
            float(head.get("normalizer_eps", 0.0)),
        )
    dropout = head.get("dropout", {"p": 0.0})
    return ValueNet(layers, head["activation"], float(dropout["p"]), normalizer)


__all__ = [
    "BUILTIN",
    "BUILTIN_FILES",
    "BUILTIN_NAMES",
    "FORMAT",
    "FORMAT_VERSION",
    "HEADER_KEY",
    "INFERENCE_MODES",
    "MAX_PASSES",
    "METHODS",
    "MIN_PASSES",
    "EstimatorFile",
    "LoadedEstimator",
    "check_passes",
    "estimator_from_parts",
    "file_sha256",
    "load_estimator",
    "net_problem",
    "resolve_estimator_path",
]
