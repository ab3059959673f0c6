"""The error hierarchy every travdata module raises; the CLI turns these into one-line messages."""

from __future__ import annotations


class TravdataError(Exception):
    """Root of every error travdata raises on purpose: bad input, bad config, bad artifact."""


class CorruptLogError(TravdataError):
    """A log file cannot be read: truncated, corrupt, empty, or a message that does not decode."""


class MissingTopicError(TravdataError):
    """A topic the mapping requires is absent from a log."""


class UnknownMessageTypeError(TravdataError):
    """A topic carries a message type no decoder handles."""


class FeatureSpecError(TravdataError):
    """A dataset does not have the features (names, shapes) a consumer expects."""


class ConfigError(TravdataError):
    """A user-written config or mapping file is invalid."""


class EstimatorError(TravdataError):
    """A traversability estimator file or critic checkpoint is invalid or does not fit."""


class CheckpointError(TravdataError):
    """A learner checkpoint, replay buffer or encoder artifact is missing, corrupt or does not fit."""


__all__ = [
    "CheckpointError",
    "ConfigError",
    "CorruptLogError",
    "EstimatorError",
    "FeatureSpecError",
    "MissingTopicError",
    "TravdataError",
    "UnknownMessageTypeError",
]
