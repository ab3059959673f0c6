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


def _dependencies(module: str, path: Path) -> set[str]:
    """Modules whose code runs when `module`'s imports run (at its top or inside its functions): each imported
    module, a `from package import submodule`'s submodule, and every package __init__ on the way that `module`
    does not itself sit in (its own packages' __init__ have run before it)."""
    named = set()
    package = module.split(".") if path.name == "__init__.py" else module.split(".")[:-1]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            named.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = package[: len(package) - node.level + 1] if node.level else []
            target = ".".join([*base, *([node.module] if node.module else [])])
            named.add(target)
            named.update(f"{target}.{alias.name}" for alias in node.names)
    deps = set()
    for target in (t for t in named if t in MODULES):
        parts = target.split(".")
        deps.update(".".join(parts[:i]) for i in range(2, len(parts) + 1))
    inside = {".".join(module.split(".")[:i]) for i in range(1, module.count(".") + 2)}
    return {d for d in deps if d in MODULES and d not in inside}


def test_no_import_cycles_not_even_through_a_package_init() -> None:
    from graphlib import CycleError, TopologicalSorter

    graph = {m: _dependencies(m, p) for m, p in MODULES.items()}
    try:
        TopologicalSorter(graph).prepare()
    except CycleError as exc:
        cycle = exc.args[1]
        pytest.fail(f"import cycle (imports inside functions count): {' -> '.join(reversed(cycle))}")
