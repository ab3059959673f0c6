"""JSON Schemas of every config and result file travdata reads or writes (installed as travdata.schemas).

`load_config` is the one way a user-written YAML config is read: every problem (not UTF-8 text, a YAML syntax
error, not a mapping, a schema violation, a NaN or infinity that JSON Schema cannot see) becomes one ConfigError
line that names the file and what to fix.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator
from functools import cache
from importlib.resources import files
from pathlib import Path
from typing import Any

import yaml

from travdata.errors import ConfigError


@cache
def load_schema(name: str) -> dict[str, Any]:
    """The JSON Schema `schemas/<name>.schema.json` as a dict."""
    return json.loads(files("travdata.schemas").joinpath(f"{name}.schema.json").read_text())


def _where(path: list[Any]) -> str:
    return "/".join(map(str, path)) or "<top level>"


def validate(instance: Any, name: str, where: str) -> None:
    """Validate `instance` against schema `name`; raise ConfigError listing every problem, naming `where`."""
    import jsonschema  # ~50 ms; only commands that read a config pay for it

    validator = jsonschema.Draft202012Validator(load_schema(name))
    problems = sorted(validator.iter_errors(instance), key=lambda e: list(e.absolute_path))
    if problems:
        found = "; ".join(f"at {_where(list(p.absolute_path))}: {p.message}" for p in problems)
        raise ConfigError(f"{where} does not match the {name} schema ({found})")


def _non_finite(value: Any, path: list[Any]) -> Iterator[str]:
    if isinstance(value, float) and not math.isfinite(value):
        yield f"{_where(path)} is {value}"
    elif isinstance(value, dict):
        for key, item in value.items():
            yield from _non_finite(item, [*path, key])
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from _non_finite(item, [*path, i])


def load_config(path: Path, name: str, what: str) -> dict[str, Any]:
    """Read the YAML file `path`, check it against schema `name` and return it (an empty file is `{}`).

    `what` names the file in messages ("mapping file", "benchmark config"). Refuses, with one line each: a file
    that cannot be read or is not UTF-8 text, a YAML syntax error (with its line and column), a document that is
    not a mapping, schema violations (all of them at once) and any NaN or infinite number.
    """
    path = Path(path)
    where = f"{what} {path}"
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"cannot read {where}: {exc.strerror or exc}") from exc
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{where} is not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}); it must be a YAML file"
        ) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{where}: {_yaml_problem(exc)}; fix the YAML syntax there") from None
    if data is None:
        data = {}
    validate(data, name, where)
    bad = list(_non_finite(data, []))
    if bad:
        raise ConfigError(f"{where}: {'; '.join(bad)}; numbers must be finite (use null where it means no limit)")
    return data


def _yaml_problem(exc: yaml.YAMLError) -> str:
    """'line L, column C: PROBLEM' from a YAML error (its marks are 0-based)."""
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc)
    context = getattr(exc, "context", None)
    text = f"{context}, {problem}" if context else problem
    if mark is None:
        return f"YAML error: {text}"
    return f"YAML error at line {mark.line + 1}, column {mark.column + 1}: {text}"


__all__ = ["load_config", "load_schema", "validate"]
