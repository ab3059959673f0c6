"""Fixtures for the label tests (builders in label_builders.py)."""

from __future__ import annotations

from pathlib import Path

import pytest
from label_builders import make_dataset, value_estimator


@pytest.fixture(scope="session")
def dataset_root(tmp_path_factory) -> Path:
    """A small video dataset, written once per session; tests must not modify it."""
    return make_dataset(tmp_path_factory.mktemp("ds") / "synthetic")


@pytest.fixture
def estimator_path(tmp_path) -> Path:
    """A saved 'value' estimator file."""
    path = tmp_path / "est.safetensors"
    value_estimator().save(path)
    return path
