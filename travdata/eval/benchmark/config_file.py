"""Benchmark config files: YAML profile overrides, validated by schemas/benchmark_config.schema.json."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from travdata.errors import ConfigError


def load_overrides(path: Path) -> dict[str, Any]:
    """Profile field overrides from a YAML mapping (unknown keys are refused by the schema)."""
    from travdata.schemas import validate

    try:
        data = yaml.safe_load(Path(path).read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"cannot read benchmark config {path}: {exc}") from exc
    validate(data, "benchmark_config", f"benchmark config {path}")
    return {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}


__all__ = ["load_overrides"]
