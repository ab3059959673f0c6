"""Learner checkpoints as a directory: tensors in `model.safetensors`, everything else in `state.json`.

Neither file can run code when loaded (no pickle), so a checkpoint from elsewhere is safe to open. Optimiser
moments and the learner's random generator are saved too, so a resumed run continues bit for bit.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

from travdata.errors import CheckpointError
from travdata.io.provenance import current_provenance

TENSORS_FILE = "model.safetensors"
"""Name of the tensor file inside a checkpoint directory."""
STATE_FILE = "state.json"
"""Name of the JSON file (config, counters, optimiser hyper-parameters) inside a checkpoint directory."""
FORMAT = "travdata.learner/1"
"""Format tag written into state.json and checked on load."""


def optimizer_tensors(opt: torch.optim.Optimizer, prefix: str) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    """Split an optimiser's state dict into tensors (keyed `prefix.<param>.<name>`) and JSON-ready groups."""
    sd = opt.state_dict()
    tensors = {}
    for pid, state in sd["state"].items():
        for name, value in state.items():
            tensors[f"{prefix}.{pid}.{name}"] = torch.as_tensor(value).clone()
    return tensors, {"param_groups": sd["param_groups"], "state_ids": sorted(sd["state"])}


def load_optimizer(
    opt: torch.optim.Optimizer, tensors: dict[str, torch.Tensor], prefix: str, groups: dict[str, Any]
) -> None:
    """Inverse of `optimizer_tensors`: restore moments and step counts into `opt`."""
    state: dict[int, dict[str, torch.Tensor]] = {}
    for key, value in tensors.items():
        if key.startswith(prefix + "."):
            pid, name = key[len(prefix) + 1 :].split(".", 1)
            state.setdefault(int(pid), {})[name] = value
    if sorted(state) != groups["state_ids"]:
        raise CheckpointError(f"optimiser '{prefix}': saved state ids {groups['state_ids']} != found {sorted(state)}")
    # hyper-parameters come from the checkpoint, the implementation switches from the running code: a
    # checkpoint written before Adam became fused resumes on the fused kernel too
    implementation = ("fused", "foreach", "capturable", "differentiable")
    param_groups = [
        {**saved, **{k: live[k] for k in implementation if k in live}}
        for saved, live in zip(groups["param_groups"], opt.param_groups, strict=False)
    ]
    opt.load_state_dict({"state": state, "param_groups": param_groups})


def save_checkpoint(path: Path, tensors: dict[str, torch.Tensor], state: dict[str, Any]) -> None:
    """Write `tensors` and the JSON-ready `state` into directory `path` (created if missing)."""
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    save_file({k: v.detach().contiguous().cpu() for k, v in tensors.items()}, str(path / TENSORS_FILE))
    meta = {"format": FORMAT, "travdata_version": travdata_version()}
    (path / STATE_FILE).write_text(json.dumps(meta | state, indent=1))


def load_checkpoint(path: Path) -> tuple[dict[str, torch.Tensor], dict[str, Any]]:
    """Read a checkpoint directory written by `save_checkpoint`; CheckpointError says what is wrong."""
    path = Path(path)
    try:
        state = json.loads((path / STATE_FILE).read_text())
        tensors = load_file(str(path / TENSORS_FILE))
    except (OSError, json.JSONDecodeError, SafetensorError) as err:
        raise CheckpointError(
            f"{path}: cannot read a learner checkpoint ({err}); expected {TENSORS_FILE} and {STATE_FILE} "
            "written by Learner.save"
        ) from err
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        raise CheckpointError(f"{path / STATE_FILE}: format tag is not '{FORMAT}'; not a travdata learner")
    return tensors, state


def checked_config(path: Path, state: dict[str, Any], learner: str, config_type: type) -> Any:
    """The learner config stored in `state`, after checking it was saved by `learner` with a `config_type`.

    Call inside `reading(path)`, so a missing entry becomes a CheckpointError too.
    """
    from travdata.eval.agents.config import config_from_dict  # lazy: config is independent of checkpoints

    if state.get("learner") != learner:
        raise CheckpointError(f"{path}: holds a {state.get('learner')!r}, not a {learner}")
    config = config_from_dict(state["config"], str(path))
    if not isinstance(config, config_type):
        raise CheckpointError(f"{path}: config kind {type(config).__name__} is not {config_type.__name__}")
    return config


@contextmanager
def reading(path: Path) -> Iterator[None]:
    """Turn a missing or malformed entry met while rebuilding a learner into a CheckpointError."""
    try:
        yield
    except (KeyError, TypeError, ValueError, IndexError) as err:
        raise CheckpointError(
            f"{path}: checkpoint entry missing or malformed ({err!r}); re-save it with Learner.save"
        ) from err


def travdata_version() -> str:
    """The installed travdata version, written into every checkpoint (from the one provenance record)."""
    return current_provenance().travdata_version


def load_module(module: torch.nn.Module, tensors: dict[str, torch.Tensor], prefix: str, where: Path) -> None:
    """Load the `prefix.`-keyed tensors into `module`, failing on missing, extra or misshapen entries."""
    sub = {k[len(prefix) + 1 :]: v for k, v in tensors.items() if k.startswith(prefix + ".")}
    try:
        module.load_state_dict(sub, strict=True)
    except RuntimeError as err:
        raise CheckpointError(f"{where}: '{prefix}' weights do not fit the network: {err}") from err


__all__ = [
    "FORMAT",
    "STATE_FILE",
    "TENSORS_FILE",
    "load_checkpoint",
    "load_module",
    "load_optimizer",
    "optimizer_tensors",
    "reading",
    "save_checkpoint",
]
