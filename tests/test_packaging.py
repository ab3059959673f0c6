"""Every package and data file of the source tree is named in pyproject.toml, so a (non-editable) install ships it."""

from __future__ import annotations

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIG = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]


def package_folder(name: str) -> Path:
    """The source folder of package `name` under pyproject's package-dir mapping."""
    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        root = CONFIG["package-dir"].get(".".join(parts[:i]))
        if root is not None:
            return ROOT / root / Path(*parts[i:])
    raise AssertionError(f"{name} is under no package-dir entry")


def test_every_package_folder_is_listed_in_pyproject() -> None:
    listed = set(CONFIG["packages"])
    found = set()
    for name, folder in CONFIG["package-dir"].items():
        for init in (ROOT / folder).rglob("__init__.py"):
            rel = init.parent.relative_to(ROOT / folder)
            found.add(".".join([name, *rel.parts]))
    missing = sorted(found - listed)
    assert not missing, f"packages missing from pyproject.toml's [tool.setuptools] packages: {missing}"
    # The rest are data-only packages (asset folders): each must exist and have package-data patterns.
    data_only = listed - found
    absent = sorted(n for n in data_only if not package_folder(n).is_dir())
    assert not absent, f"pyproject.toml lists packages that do not exist: {absent}"
    unlisted = sorted(n for n in data_only if n not in CONFIG["package-data"])
    assert not unlisted, f"data-only packages without package-data patterns: {unlisted}"


def test_every_data_file_is_matched_by_package_data() -> None:
    # A new kind of asset (another file extension) would otherwise be left out of the wheel without a word.
    unmatched = []
    for name in sorted(CONFIG["packages"]):
        folder, patterns = package_folder(name), CONFIG["package-data"].get(name, [])
        shipped = {p for pattern in patterns for p in folder.glob(pattern)}
        files = [p for p in sorted(folder.iterdir()) if p.is_file() and p.suffix != ".py"]  # modules ship as code
        unmatched += [str(p.relative_to(ROOT)) for p in files if p not in shipped]
    assert not unmatched, f"files no package-data pattern ships: {unmatched}"


def test_declared_license_ships_its_text() -> None:
    # The SPDX id alone tells a user which licence; the wheel and sdist must carry the text itself.
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    files = project.get("license-files", [])
    assert files, "pyproject.toml names no license-files"
    for name in files:
        text = (ROOT / name).read_text()
        assert project["license"] == "Apache-2.0" and "Apache License" in text and "Version 2.0" in text, name
