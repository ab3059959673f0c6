"""Topic mappings: which log topics feed which dataset features, and how each is resampled.

A mapping is a preset (`go1`) optionally overridden by a YAML file validated against
schemas/topic_mapping.schema.json. Resampling modes and staleness limits are part of the mapping so a user
can loosen them for a robot that publishes slowly.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from travdata.errors import ConfigError
from travdata.io import features as F
from travdata.schemas import load_config

TIME_SOURCES = ("header", "log")
"""header: each message's header stamp (log time for messages without one); log: the recorder's time."""

ROLES = ("color", "depth", "odometry", "command", "goal", "imu", "joints", "locomotion_state", "ground_truth",
         "last_action")
"""Every role a mapping may name. `last_action` (the locomotion policy's previous output) is in no preset: a
mapping file enables it by naming its topic, e.g. `last_action: {topics: [/locomotion/last_action]}`."""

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
    "last_action": "hold",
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
    "last_action": (F.LOCO_LAST_ACTION,),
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
        problems = mapping_problems(self.roles, self.time_source, self.gap_s, self.min_episode_frames)
        if problems:
            raise ConfigError(f"mapping {self.name}: {'; '.join(problems)}")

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


def _positive_seconds(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value) and value > 0


def mapping_problems(roles: Mapping[str, RoleMapping], time_source: str, gap_s: float,
                     min_episode_frames: int) -> list[str]:
    """Every reason these settings cannot be a mapping (empty when they can), each saying what to change.

    Checked in code as well as by the schema, because JSON Schema cannot reject NaN and mappings are also
    built in Python.
    """
    problems = []
    if time_source not in TIME_SOURCES:
        problems.append(f"time_source must be one of {', '.join(TIME_SOURCES)}, not {time_source!r}")
    if not _positive_seconds(gap_s):
        problems.append(f"gap_s must be a finite number of seconds > 0, not {gap_s!r}")
    if isinstance(min_episode_frames, bool) or not isinstance(min_episode_frames, int) or min_episode_frames < 1:
        problems.append(f"min_episode_frames must be an integer >= 1, not {min_episode_frames!r}")
    unknown = sorted(set(roles) - set(ROLES))
    if unknown:
        problems.append(f"unknown roles {unknown}; known: {', '.join(ROLES)}")
    owners: dict[str, list[str]] = {}
    for role, m in roles.items():
        limit = m.max_staleness_s
        if limit is not None and not _positive_seconds(limit):
            problems.append(f"role {role!r}: max_staleness_s must be a finite number of seconds > 0 or null "
                            f"(no limit), not {limit!r}")
        if m.enabled and not m.topics:
            problems.append(f"role {role!r} is enabled but names no topics")
        if m.enabled:
            for topic in dict.fromkeys(m.topics):
                owners.setdefault(topic, []).append(role)
    for topic, owning in owners.items():
        if len(owning) > 1:
            problems.append(f"topic {topic} is mapped to roles {', '.join(owning)}; a topic feeds one role, so "
                            f"remove it from all but one (or disable the others with enabled: false)")
    return problems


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
    """The preset (default go1), overridden by the YAML file at `path` when given.

    Every problem in the file (unreadable, not UTF-8, YAML syntax, schema, NaN, one topic in two roles) is one
    ConfigError naming the file.
    """
    if preset is not None and preset not in PRESETS:
        raise ConfigError(f"unknown preset {preset!r}; choose one of {', '.join(PRESETS)}")
    if path is None:
        return PRESETS[preset or "go1"]
    where = f"mapping file {path}"
    data = load_config(path, "topic_mapping", "mapping file")
    base = PRESETS[data.get("preset", preset or "go1")]
    roles = dict(base.roles)
    for role, override in (data.get("roles") or {}).items():
        current = roles.get(role, RoleMapping(topics=()))
        roles[role] = replace(
            current,
            topics=tuple(override.get("topics", current.topics)),
            required=override.get("required", current.required),
            max_staleness_s=override.get("max_staleness_s", current.max_staleness_s),
            enabled=override.get("enabled", current.enabled),
        )
    time_source = data.get("time_source", base.time_source)
    gap_s = data.get("gap_s", base.gap_s)
    min_episode_frames = data.get("min_episode_frames", base.min_episode_frames)
    problems = mapping_problems(roles, time_source, gap_s, min_episode_frames)
    if problems:
        raise ConfigError(f"{where}: {'; '.join(problems)}")
    return TopicMapping(
        name=f"{base.name}+{Path(path).name}",
        roles=roles,
        time_source=time_source,
        gap_s=float(gap_s),
        min_episode_frames=int(min_episode_frames),
    )


__all__ = [
    "GO1",
    "INTERPOLATION",
    "PRESETS",
    "ROLES",
    "ROLE_FEATURES",
    "TIME_SOURCES",
    "RoleMapping",
    "TopicMapping",
    "load_mapping",
    "mapping_problems",
]
