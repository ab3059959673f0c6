"""Where an output came from: travdata's version and commit, the versions of the packages it ran on, the machine.

`convert`, `relabel`, `sim record` and `benchmark` all write `current_provenance().to_dict()` under the key
`"provenance"` of the record they leave beside their output, so the four can be compared field by field.
Versions are read from the installed distributions' metadata (`importlib.metadata`), never by importing the
package, so this module costs no torch or mujoco import and suits the CLI's fast paths.
"""

from __future__ import annotations

import os
import platform
import subprocess
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cache
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path
from typing import Any

from travdata import __version__

PROVENANCE_KEY = "provenance"
"""The key under which every output record carries `Provenance.to_dict()`."""
PACKAGES = ("torch", "mujoco", "lerobot", "gymnasium", "rosbags", "mcap", "numpy")
"""Distributions whose installed versions a provenance record names (None where one is not installed)."""
GIT_TIMEOUT_S = 2.0
"""Longest a git lookup may take before the commit is recorded as unknown (a slow network file system)."""
PACKAGE_DIR = Path(__file__).resolve().parent.parent
"""The travdata package's folder; its parent is the checkout's top level in a source tree."""


@dataclass(frozen=True)
class Machine:
    """The computer an output was made on."""

    platform: str
    """`platform.platform()`, e.g. "Linux-6.8.0-x86_64-with-glibc2.39"."""
    processor: str
    """`platform.processor()`, or the machine type ("x86_64") where the former is empty."""
    cpus: int | None
    """Logical CPUs (`os.cpu_count()`); None where unknown."""
    memory_bytes: int | None
    """Total physical memory; None where the system does not say (no `os.sysconf` names for it)."""


@dataclass(frozen=True)
class Provenance:
    """One process's travdata version and commit, package versions and machine (fixed for its lifetime)."""

    travdata_version: str
    """The installed travdata version ("0.0.0+source" for a source tree that is not installed)."""
    git_commit: str | None
    """HEAD of the git checkout the travdata package is imported from; None outside one (a wheel install)."""
    git_dirty: bool | None
    """Whether tracked files differ from that commit; None where there is no commit or git could not tell."""
    python: str
    """`platform.python_version()`."""
    packages: tuple[tuple[str, str | None], ...]
    """(distribution, version or None) for each name of PACKAGES, in that order."""
    machine: Machine

    def to_dict(self) -> dict[str, Any]:
        """The JSON-ready form (schemas' `$defs/provenance`)."""
        return {
            "travdata_version": self.travdata_version,
            "git_commit": self.git_commit,
            "git_dirty": self.git_dirty,
            "python": self.python,
            "packages": dict(self.packages),
            "machine": {
                "platform": self.machine.platform,
                "processor": self.machine.processor,
                "cpus": self.machine.cpus,
                "memory_bytes": self.machine.memory_bytes,
            },
        }


def package_version(name: str) -> str | None:
    """The installed version of distribution `name`, or None where it is not installed (nothing is imported)."""
    try:
        return version(name)
    except PackageNotFoundError:
        return None


def package_versions(names: Iterable[str]) -> dict[str, str | None]:
    """`package_version` of each of `names`, in order."""
    return {name: package_version(name) for name in names}


def _git(*args: str) -> str | None:
    """Stdout of `git -C <checkout> args`, or None where git is missing, fails or is slower than GIT_TIMEOUT_S."""
    try:
        proc = subprocess.run(
            # --no-optional-locks: `status` must not take .git/index.lock from someone committing in the same tree.
            ["git", "--no-optional-locks", "-C", str(PACKAGE_DIR.parent), *args],
            capture_output=True,
            text=True,
            timeout=GIT_TIMEOUT_S,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return proc.stdout if proc.returncode == 0 else None


def git_commit() -> tuple[str | None, bool | None]:
    """(HEAD's commit, whether tracked files are modified) of the checkout travdata is imported from.

    (None, None) unless the package's folder sits at the top level of a git work tree: an installed wheel in a
    virtual environment that itself lies inside some other repository must not report that repository's commit.
    """
    out = _git("rev-parse", "--show-toplevel", "HEAD")
    lines = out.split() if out else []
    if len(lines) != 2 or Path(lines[0]).resolve() != PACKAGE_DIR.parent:
        return None, None
    status = _git("status", "--porcelain", "--untracked-files=no")
    return lines[1], (None if status is None else bool(status.strip()))


def _memory_bytes() -> int | None:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, ValueError, OSError):  # not POSIX, or the names are unknown here
        return None


def machine() -> Machine:
    """This computer's platform, processor, CPU count and memory."""
    return Machine(
        platform=platform.platform(),
        processor=platform.processor() or platform.machine(),
        cpus=os.cpu_count(),
        memory_bytes=_memory_bytes(),
    )


@cache
def current_provenance() -> Provenance:
    """This process's provenance, looked up once (git runs at most twice per process)."""
    commit, dirty = git_commit()
    return Provenance(
        travdata_version=__version__,
        git_commit=commit,
        git_dirty=dirty,
        python=platform.python_version(),
        packages=tuple(package_versions(PACKAGES).items()),
        machine=machine(),
    )


__all__ = [
    "GIT_TIMEOUT_S",
    "PACKAGES",
    "PROVENANCE_KEY",
    "Machine",
    "Provenance",
    "current_provenance",
    "git_commit",
    "machine",
    "package_version",
    "package_versions",
]
