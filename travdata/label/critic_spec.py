"""Critic input specs as files: YAML/JSON (schemas/critic_input_spec.schema.json) and the shipped presets.

A spec file is an ordered list of blocks (see `travdata.io.critic_obs`): features selected by index or by name,
scaled, offset, constants, projected gravity, the previous frame. `--input-spec` takes a path or a preset name;
presets live in travdata/label/assets/critic_specs/<name>.yaml (`legged_gym-go1`: legged_gym's 48-value Go1/A1
observation).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path

from travdata.errors import ConfigError, FeatureSpecError
from travdata.io.critic_obs import CriticInputSpec
from travdata.label.estimators import check_features, feature_names, spec_requirements
from travdata.schemas import load_config, validate

SCHEMA = "critic_input_spec"
"""Schema name (schemas/critic_input_spec.schema.json)."""
PRESET_DIR = ("assets", "critic_specs")
"""Where presets live inside the travdata.label package."""


@dataclass(frozen=True)
class CriticSpecFile:
    """A critic input spec as read from a file or preset, with where it came from."""

    spec: CriticInputSpec
    name: str
    """The file's `name` (a preset's name), else the file's stem."""
    source: str
    """`preset:<name>` or the file's path."""
    description: str = ""


def preset_names() -> list[str]:
    """Names of the shipped presets, sorted."""
    folder = files("travdata.label").joinpath(*PRESET_DIR)
    if not folder.is_dir():
        return []
    return sorted(p.name.removesuffix(".yaml") for p in folder.iterdir() if p.name.endswith(".yaml"))


def preset_path(name: str) -> Path:
    """The file of preset `name`; ConfigError listing the presets when there is none."""
    path = Path(str(files("travdata.label").joinpath(*PRESET_DIR, f"{name}.yaml")))
    if not path.is_file():
        raise ConfigError(
            f"no critic input spec preset named {name!r} and no such file; presets: {', '.join(preset_names())}"
        )
    return path


def load_critic_spec(name_or_path: str | Path) -> CriticSpecFile:
    """The spec a `--input-spec` value names: an existing YAML/JSON file, else a preset name.

    Raises ConfigError naming the file (and the block) for unreadable files, schema violations and blocks that
    contradict themselves (e.g. a select of 2 components with size 3).
    """
    path = Path(name_or_path)
    if path.is_file():
        source = str(path)
    else:
        path = preset_path(str(name_or_path))
        source = f"preset:{name_or_path}"
    data = load_config(path, SCHEMA, "critic input spec")
    entries = []
    for i, block in enumerate(data["blocks"]):
        try:
            entries.append(CriticInputSpec.from_list([block]).entries[0])
        except FeatureSpecError as exc:
            raise ConfigError(f"critic input spec {path}: block {i}: {exc}") from exc
    return CriticSpecFile(
        spec=CriticInputSpec(tuple(entries)),
        name=str(data.get("name", path.stem)),
        source=source,
        description=str(data.get("description", "")),
    )


def bind_to_features(spec: CriticInputSpec, features: Mapping[str, Mapping], where: str) -> CriticInputSpec:
    """`spec` checked against a feature table and bound to its names, before any data is read or simulated.

    `features` is shaped like LeRobot's meta.features ({name: {"shape": [...], "names": [...] | None}}): a
    dataset's, or the simulator's own columns when `estimator fit` builds a foreign critic's inputs from
    rollouts. Raises FeatureSpecError listing every missing feature and wrong width at once (naming `where`),
    or naming a joint the features lack.
    """
    shapes = {name: tuple(info.get("shape", ())) for name, info in features.items()}
    check_features(spec_requirements(spec), shapes, where)
    try:
        return spec.bind(feature_names(features) or {})
    except FeatureSpecError as exc:
        raise FeatureSpecError(f"{where}: {exc}") from exc


def spec_document(spec: CriticInputSpec, name: str, description: str = "") -> dict:
    """A spec file's content (validated against the schema) for `spec`, e.g. to save the builtin layout."""
    doc = {"format": "travdata.critic_input_spec", "format_version": 1, "name": name, "blocks": spec.to_list()}
    if description:
        doc["description"] = description
    validate(doc, SCHEMA, f"critic input spec {name}")
    return doc


__all__ = [
    "SCHEMA",
    "CriticSpecFile",
    "bind_to_features",
    "load_critic_spec",
    "preset_names",
    "preset_path",
    "spec_document",
]
