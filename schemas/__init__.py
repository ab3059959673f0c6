"""JSON Schemas of every config and result file travdata reads or writes (installed as travdata.schemas)."""

from __future__ import annotations

import json
from functools import cache
from importlib.resources import files
from typing import Any


@cache
def load_schema(name: str) -> dict[str, Any]:
    """The JSON Schema `schemas/<name>.schema.json` as a dict."""
    return json.loads(files("travdata.schemas").joinpath(f"{name}.schema.json").read_text())


def validate(instance: Any, name: str, where: str) -> None:
    """Validate `instance` against schema `name`; raise ConfigError listing every problem, naming `where`."""
    import jsonschema

    from travdata.errors import ConfigError

    validator = jsonschema.Draft202012Validator(load_schema(name))
    problems = sorted(validator.iter_errors(instance), key=lambda e: list(e.absolute_path))
    if problems:
        lines = [f"  - at {'/'.join(map(str, p.absolute_path)) or '<root>'}: {p.message}" for p in problems]
        raise ConfigError(f"{where} does not match the {name} schema:\n" + "\n".join(lines))


__all__ = ["load_schema", "validate"]
