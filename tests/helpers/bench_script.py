"""Load a script of bench/ as a module, so tests can call its functions and patch its paths."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

BENCH = Path(__file__).resolve().parents[2] / "bench"


def load_bench_script(name: str) -> ModuleType:
    """A fresh module object of bench/<name>.py (each call executes the script's top level again)."""
    spec = importlib.util.spec_from_file_location(f"bench_{name}", BENCH / f"{name}.py")
    if spec is None or spec.loader is None:
        raise FileNotFoundError(BENCH / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    # Registered under a bench-only name before it runs: dataclasses look their module up in sys.modules.
    sys.modules[f"bench_{name}"] = module
    spec.loader.exec_module(module)
    return module
