"""Topic mappings: which log topics feed which dataset features, and how each is resampled.

A mapping is a preset (`go1`) optionally overridden by a YAML file validated against
schemas/topic_mapping.schema.json. Resampling modes and staleness limits are part of the mapping so a user
can loosen them for a robot that publishes slowly.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import yaml

from travdata.errors import ConfigError
from travdata.io import features as F

ROLES = ("color", "depth", "odometry", "command", "goal", "imu", "joints", "locomotion_state", "ground_truth")

INTERPOLATION = {
    "color": "nearest",
    "depth": "nearest",
    "odometry": "linear",
    "command": "hold",
    "goal": "hold",
    "imu": "linear",
    "joints": "linear",
    "locomotion_state": "hold",
    "ground_truth": "hold",
}
"""How each role is resampled: images take the nearest frame, odometry and velocities interpolate linearly,
low-rate signals hold the last value. Fixed per role because it follows from what the signal is."""

ROLE_FEATURES = {
    "color": (F.RGB,),
    "depth": (F.DEPTH,),
    "odometry": (F.VELOCITY, F.POSE),
    "command": (F.ACTION,),
    "goal": (F.GOAL,),
    "imu": (F.IMU_ORIENTATION, F.IMU_ANGULAR_VELOCITY, F.IMU_LINEAR_ACCELERATION),
    "joints": (F.JOINT_POSITION, F.JOINT_VELOCITY),
    "locomotion_state": (F.LOCO_JOINT_TARGETS, F.LOCO_GAIT_PHASE),
    "ground_truth": (F.GT_FRICTION, F.GT_ON_POOL, F.GT_COLLISION),
}
"""Dataset features each role produces."""


@dataclass(frozen=True)
class RoleMapping:
    """Where one role's data comes from and how stale it may get."""

    topics: tuple[str, ...]
    required: bool = False
    max_staleness_s: float | None = 0.1
    enabled: bool = True


@dataclass(frozen=True)
class TopicMapping:
    """The full mapping for one conversion."""

    name: str
    roles: dict[str, RoleMapping] = field(default_factory=dict)
    time_source: str = "header"
    """'header' (message stamps; log time for messages without a header) or 'log'."""
    gap_s: float = 1.0
    """A silence longer than this on every mapped topic starts a new episode."""
    min_episode_frames: int = 2

    def __post_init__(self) -> None:
        if self.time_source not in ("header", "log"):
            raise ConfigError(f"mapping {self.name}: time_source must be 'header' or 'log', not {self.time_source!r}")
        unknown = set(self.roles) - set(ROLES)
        if unknown:
            raise ConfigError(f"mapping {self.name}: unknown roles {sorted(unknown)}; known: {', '.join(ROLES)}")

    def active_roles(self) -> dict[str, RoleMapping]:
        """Enabled roles in ROLES order."""
        return {r: self.roles[r] for r in ROLES if r in self.roles and self.roles[r].enabled}

    def to_dict(self) -> dict[str, Any]:
        """JSON/YAML-ready form, recorded in the dataset's metadata."""
        return {
            "name": self.name,
            "time_source": self.time_source,
            "gap_s": self.gap_s,
            "min_episode_frames": self.min_episode_frames,
            "roles": {
                r: {"topics": list(m.topics), "required": m.required, "max_staleness_s": m.max_staleness_s,
                    "enabled": m.enabled, "interpolation": INTERPOLATION[r]}
                for r, m in self.roles.items()
            },
        }


GO1 = TopicMapping(
    name="go1",
    roles={
        "color": RoleMapping(("/camera/color/image_raw", "/camera/color/image_raw/compressed"), True, 0.1),
        "depth": RoleMapping(("/camera/depth/image_rect_raw", "/camera/depth/image_rect_raw/compressedDepth"),
                             True, 0.1),
        "odometry": RoleMapping(("/odom",), True, 0.1),
        "command": RoleMapping(("/cmd_vel",), True, 1.0),
        "goal": RoleMapping(("/goal_pose",), False, None),
        "imu": RoleMapping(("/imu/data",), False, 0.05),
        "joints": RoleMapping(("/joint_states",), False, 0.1),
        "locomotion_state": RoleMapping(("/locomotion/state",), False, 0.1),
        "ground_truth": RoleMapping(("/ground_truth",), False, 0.1),
    },
)
"""A Unitree Go1 with a RealSense, as the paper's robot publishes; simulated runs use the same topics."""

PRESETS = {"go1": GO1}


def load_mapping(preset: str | None = None, path: Path | None = None) -> TopicMapping:
    """The preset (default go1), overridden by the YAML file at `path` when given."""
    if preset is not None and preset not in PRESETS:
        raise ConfigError(f"unknown preset {preset!r}; choose one of {', '.join(PRESETS)}")
    if path is None:
        return PRESETS[preset or "go1"]
    from travdata.schemas import validate

    try:
        data = yaml.safe_load(Path(path).read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"cannot read mapping file {path}: {exc}") from exc
    validate(data, "topic_mapping", f"mapping file {path}")
    base = PRESETS[data.get("preset", preset or "go1")]
    roles = dict(base.roles)
    for role, override in (data.get("roles") or {}).items():
        current = roles.get(role, RoleMapping(topics=()))
        updated = replace(
            current,
            topics=tuple(override.get("topics", current.topics)),
            required=override.get("required", current.required),
            max_staleness_s=override.get("max_staleness_s", current.max_staleness_s),
            enabled=override.get("enabled", current.enabled),
        )
        if updated.enabled and not updated.topics:
            raise ConfigError(f"mapping file {path}: role {role!r} is enabled but names no topics")
        roles[role] = updated
    return TopicMapping(
        name=f"{base.name}+{Path(path).name}",
        roles=roles,
        time_source=data.get("time_source", base.time_source),
        gap_s=float(data.get("gap_s", base.gap_s)),
        min_episode_frames=int(data.get("min_episode_frames", base.min_episode_frames)),
    )


__all__ = ["GO1", "INTERPOLATION", "PRESETS", "ROLES", "ROLE_FEATURES", "RoleMapping", "TopicMapping", "load_mapping"]
