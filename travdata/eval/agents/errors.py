"""Errors of the learners package: a checkpoint or artifact that cannot be loaded."""

from __future__ import annotations

from travdata.errors import TravdataError


class CheckpointError(TravdataError):
    """A learner checkpoint, replay buffer or encoder artifact is missing, corrupt or does not fit."""


__all__ = ["CheckpointError"]
