"""The output rule every writer follows: never write into, over or around an input, and replace only datasets.

A command that writes a folder calls `check_output_dir` before it starts any work; a command that writes one
file calls `check_output_file`. Both raise `ConfigError` with one line naming the output and why it is refused,
so a mistyped `--out` can never delete a user's logs or an unrelated folder, even with `--overwrite`.
"""

from __future__ import annotations

import os
import re
import shutil
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path

from travdata.errors import ConfigError

DATASET_MARKER = Path("meta") / "info.json"
"""The file that makes a folder a LeRobot (and so a travdata) dataset; only such folders may be overwritten."""


def is_dataset_dir(path: Path) -> bool:
    """Whether `path` is a folder holding a LeRobot dataset (it has meta/info.json)."""
    path = Path(path)
    return path.is_dir() and (path / DATASET_MARKER).is_file()


def _shown(path: Path, real: Path) -> str:
    """`path` as the user gave it, with the folder it really is when a symlink or `..` hides that."""
    return str(path) if Path(path).absolute() == real else f"{path} (which is {real})"


def _check_not_symlink(out: Path, what: str) -> None:
    # Replacing a symlink would replace the link, not the folder it points to, and rmtree refuses links:
    # make the user say which one they mean.
    if out.is_symlink():
        raise ConfigError(f"{what} {out} is a symbolic link to {out.resolve()}; pass the real path instead")


def _check_apart_from_inputs(out: Path, real_out: Path, inputs: Sequence[Path], what: str) -> None:
    """Refuse `out` when it is, contains, or lies inside an input (all resolved, symlinks followed)."""
    for given in inputs:
        real_in = Path(given).resolve()
        if real_out == real_in:
            why = f"is the input {_shown(Path(given), real_in)}"
        elif real_in.is_relative_to(real_out):
            why = f"contains the input {_shown(Path(given), real_in)}"
        elif real_out.is_relative_to(real_in):
            why = f"is inside the input {_shown(Path(given), real_in)}"
        else:
            continue
        raise ConfigError(f"{what} {_shown(out, real_out)} {why}; choose a {what} outside the inputs")


def check_output_dir(out: Path, inputs: Sequence[Path], overwrite: bool, what: str = "--out") -> None:
    """Refuse an output folder that a writer must not create or replace; return quietly when it may.

    Refused (ConfigError, one line naming `out` and why): `out` is, contains or is inside any of `inputs`
    (compared after resolving symlinks and `..`, so a link to the log folder counts as the log folder); `out` is
    a symbolic link; `out` exists and `overwrite` is False; `out` exists and is not a dataset folder
    (`is_dataset_dir`), whatever `overwrite` says: a file, or a folder of anything else, is never replaced.
    `what` names the option in the message (e.g. "--out", "--dataset-out").
    Call it before any work starts; it writes nothing.
    """
    _check_folder(out, inputs, overwrite, what, is_dataset_dir, f"dataset (no {DATASET_MARKER.as_posix()})")


def is_rosbag2_dir(path: Path) -> bool:
    """Whether `path` is a rosbag2 folder (it has metadata.yaml)."""
    path = Path(path)
    return path.is_dir() and (path / "metadata.yaml").is_file()


def check_output_log(out: Path, inputs: Sequence[Path], overwrite: bool, folder: bool, what: str = "--out") -> None:
    """Refuse a log path a recorder must not write; `folder` for a rosbag2 folder, else one file (.mcap, .bag).

    A file follows `check_output_file`; a folder follows `check_output_dir` except that the one kind of folder
    `overwrite` may replace is a rosbag2 folder (`is_rosbag2_dir`), not a dataset.
    """
    if folder:
        _check_folder(out, inputs, overwrite, what, is_rosbag2_dir, "rosbag2 log (no metadata.yaml)")
    else:
        check_output_file(out, inputs, overwrite, what)


def _check_folder(out: Path, inputs: Sequence[Path], overwrite: bool, what: str,
                  replaceable: Callable[[Path], bool], kind: str) -> None:
    out = Path(out)
    _check_not_symlink(out, what)
    real_out = out.resolve()
    _check_apart_from_inputs(out, real_out, inputs, what)
    if not out.exists():
        return
    if not overwrite:
        raise ConfigError(f"{what} {out} already exists; choose another {what} or pass --overwrite to replace it")
    noun = kind.split(" (")[0]
    if not out.is_dir():
        raise ConfigError(f"{what} {out} is a file, not a {noun} folder; --overwrite replaces only a {noun}")
    if not replaceable(out):
        raise ConfigError(f"{what} {out} is a folder but not a {kind}; --overwrite replaces only a {noun}: "
                          "choose another or remove it yourself")


def check_output_file(out: Path, inputs: Sequence[Path], overwrite: bool, what: str = "--out") -> None:
    """Refuse an output file that a writer must not create or replace; return quietly when it may.

    Refused (ConfigError, one line naming `out` and why): `out` is one of `inputs` (resolved, symlinks followed)
    or lies inside one; `out` is an existing folder (or a link to one); `out` exists and `overwrite` is False.
    Call it before any work starts; it writes nothing.
    """
    out = Path(out)
    real_out = out.resolve()
    for given in inputs:
        real_in = Path(given).resolve()
        if real_out == real_in or real_out.is_relative_to(real_in):
            relation = "is" if real_out == real_in else "is inside"
            raise ConfigError(f"{what} {_shown(out, real_out)} {relation} the input {_shown(Path(given), real_in)}; "
                              f"choose another {what}")
    if out.is_dir():
        raise ConfigError(f"{what} {out} is a folder; give the path of a file (inside it, or elsewhere)")
    if (out.exists() or out.is_symlink()) and not overwrite:
        raise ConfigError(f"{what} {out} already exists; choose another {what} or pass --overwrite to replace it")


# Staging: a writer builds its output in a hidden sibling folder and renames it into place only when complete.

STAGING_MARK = ".partial-"
"""Staging folders are named `.<out name>.partial-<pid>-<random>` beside the output."""


def staging_prefix(out: Path) -> str:
    """The name prefix of every staging folder for the output `out`."""
    return f".{Path(out).name}{STAGING_MARK}"


def new_staging_dir(out: Path) -> Path:
    """Create and return a fresh staging folder beside `out`, named with this process's pid (see
    `remove_stale_staging`)."""
    out = Path(out)
    return Path(tempfile.mkdtemp(prefix=f"{staging_prefix(out)}{os.getpid()}-", dir=out.parent))


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, owned by someone else
        return True
    return True


def remove_stale_staging(out: Path) -> list[Path]:
    """Remove staging folders of earlier writes to `out` whose process is dead; return them.

    A writer stages in `.<name>.partial-<pid>-<random>` beside `out` and removes it itself unless it was
    killed. A folder whose pid still runs (a concurrent write, or a reused pid) is left alone, and so is one
    whose name carries no pid (written by another tool or an older travdata).
    """
    out = Path(out)
    pattern = re.compile(re.escape(staging_prefix(out)) + r"(\d+)-[^/]+")
    removed: list[Path] = []
    if not out.parent.is_dir():
        return removed
    for path in out.parent.iterdir():
        match = pattern.fullmatch(path.name)
        if match and path.is_dir() and not path.is_symlink() and not _pid_alive(int(match.group(1))):
            shutil.rmtree(path, ignore_errors=True)
            removed.append(path)
    return removed


def make_parents(folder: Path) -> list[Path]:
    """mkdir -p `folder`; return the folders it created, deepest first (for `remove_empty` after a failure)."""
    created = []
    for parent in [folder, *folder.parents]:
        if parent.exists():
            break
        created.append(parent)
    folder.mkdir(parents=True, exist_ok=True)
    return created


def remove_empty(folders: Sequence[Path]) -> None:
    """Remove the folders a failed write created (deepest first), stopping at the first that is not empty."""
    for folder in folders:
        try:
            folder.rmdir()
        except OSError:  # not empty any more (someone else wrote there) or already gone: keep it
            return


def replace_folder(new: Path, out: Path, old_place: Path) -> None:
    """Rename the finished folder `new` to `out`. An existing `out` (already checked to be replaceable) is moved
    to `old_place` first and put back if the rename fails; removing `old_place` afterwards is the caller's."""
    if not out.exists():
        new.rename(out)
        return
    out.rename(old_place)
    try:
        new.rename(out)
    except OSError:
        old_place.rename(out)  # the old dataset back before reporting the failure
        raise


__all__ = [
    "DATASET_MARKER",
    "STAGING_MARK",
    "check_output_dir",
    "check_output_file",
    "check_output_log",
    "is_dataset_dir",
    "is_rosbag2_dir",
    "make_parents",
    "new_staging_dir",
    "remove_empty",
    "remove_stale_staging",
    "replace_folder",
    "staging_prefix",
]
