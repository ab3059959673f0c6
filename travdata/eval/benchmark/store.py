"""Content-addressed stage artifacts: a stage's folder is named by the hash of everything that defines it.

`StageStore.run(name, key, build)` returns the folder of a finished stage with that key, or builds it in a
temporary folder and renames it into place when `build` returns, so an interrupted benchmark never leaves a
half-written artifact that a rerun would mistake for a finished one.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

from travdata.errors import TravdataError

MARKER = "stage.json"
"""Written last inside a finished stage folder: its name, key, digest and build time."""


def digest(key: Mapping[str, Any]) -> str:
    """SHA-256 (hex) of the canonical JSON of `key`."""
    return hashlib.sha256(json.dumps(key, sort_keys=True, default=str).encode()).hexdigest()


class StageStore:
    """Stage folders under `root`, one per (name, key digest)."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)

    def path(self, name: str, key: Mapping[str, Any]) -> Path:
        """Where the stage `name` with `key` lives (finished or not)."""
        return self.root / f"{name}-{digest(key)[:16]}"

    def resume_path(self, name: str, key: Mapping[str, Any]) -> Path:
        """Where a long stage keeps its resumable state while it is unfinished (not wiped between attempts)."""
        final = self.path(name, key)
        return final.with_name(final.name + ".resume")

    def done(self, name: str, key: Mapping[str, Any]) -> bool:
        """Whether that stage has been built."""
        return (self.path(name, key) / MARKER).exists()

    def info(self, name: str, key: Mapping[str, Any]) -> dict[str, Any]:
        """The marker of a finished stage (its `extra` holds what `build` returned)."""
        return json.loads((self.path(name, key) / MARKER).read_text())

    def run(
        self, name: str, key: Mapping[str, Any], build: Callable[[Path], Mapping[str, Any] | None]
    ) -> tuple[Path, dict[str, Any]]:
        """The finished stage folder and its marker; `build(tmp_dir)` fills a fresh folder when missing.

        `build` may return JSON-ready facts about the artifact (kept in the marker as `extra`).
        """
        final = self.path(name, key)
        if (final / MARKER).exists():
            return final, self.info(name, key)
        tmp = final.with_name(final.name + ".partial")
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir(parents=True)
        t0 = time.perf_counter()
        extra = dict(build(tmp) or {})
        marker = {"name": name, "digest": digest(key), "key": key, "seconds": time.perf_counter() - t0, "extra": extra}
        (tmp / MARKER).write_text(json.dumps(marker, indent=1, sort_keys=True, default=str))
        if final.exists():
            raise TravdataError(f"{final} exists without {MARKER}: a stage folder was left half-built; delete it")
        tmp.rename(final)
        return final, marker


__all__ = ["MARKER", "StageStore", "digest"]
