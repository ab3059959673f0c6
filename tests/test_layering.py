"""Imports flow one way: cli -> eval -> (label, sim) -> io; io imports nothing of travdata above it.

Read from the source with `ast` (nothing is imported), so an import hidden inside a function counts too.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE_DIRS = {"travdata": ROOT / "travdata", "travdata.cli": ROOT / "cli", "travdata.schemas": ROOT / "schemas"}

LAYER = {"errors": 0, "schemas": 0, "io": 1, "label": 2, "sim": 2, "eval": 3, "cli": 4}
"""Higher layers may import lower ones."""
SIBLINGS = ("label", "sim")
"""label and sim share a layer and must not import each other."""


def _modules() -> dict[str, Path]:
    found = {}
    for package, folder in PACKAGE_DIRS.items():
        for path in folder.rglob("*.py"):
            parts = [p for p in path.relative_to(folder).with_suffix("").parts if p != "__init__"]
            found[".".join([package, *parts])] = path
    return found


def _imported(module: str, path: Path) -> set[str]:
    """travdata modules that `module` imports anywhere in its source (absolute and relative imports)."""
    targets = set()
    package = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            targets.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[: len(package) - node.level + 1]
                targets.add(".".join([*base, *([node.module] if node.module else [])]))
            elif node.module:
                targets.add(node.module)
    return {t for t in targets if t == "travdata" or t.startswith("travdata.")}


def _layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


MODULES = _modules()


@pytest.mark.parametrize("module", sorted(MODULES))
def test_imports_point_down_the_layers(module: str) -> None:
    own = _layer(module)
    if own not in LAYER:
        return  # the package root (__init__: version only) is not layered
    upward = []
    for target in _imported(module, MODULES[module]):
        other = _layer(target)
        if other is None or other == own or other not in LAYER:
            continue
        if LAYER[other] > LAYER[own] or (LAYER[other] == LAYER[own] and own in SIBLINGS):
            upward.append(target)
    assert not upward, f"{module} imports {sorted(upward)} from a layer at or above its own ({own})"


def test_the_checker_sees_modules_of_every_layer() -> None:
    # Guards the test above against silently checking nothing (a moved folder, a renamed package).
    assert {_layer(m) for m in MODULES} >= set(LAYER)
    assert "travdata.io.convert.convert_many" in MODULES and "travdata.cli.app" in MODULES
