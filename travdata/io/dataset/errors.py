"""Errors of the dataset facade."""

from __future__ import annotations

from travdata.errors import TravdataError


class DatasetFileError(TravdataError):
    """A local dataset folder is missing a file or holds one that cannot be read."""


__all__ = ["DatasetFileError"]
