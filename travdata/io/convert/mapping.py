"""Topic mappings: which log topics feed which dataset features, and how each is resampled.

A mapping is a preset (`go1`) optionally overridden by a YAML file validated against
schemas/topic_mapping.schema.json. The roles it may name, and how each is resampled, are the role table's
(travdata.io.decode.roles.ROLES); staleness limits are part of the mapping so a user can loosen them for a robot
that publishes slowly. Cameras are the color and depth roles plus any number in the `cameras` block (name ->
kind, topics, CameraInfo topic), each written as its own image feature.
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from travdata.errors import ConfigError
from travdata.io.decode import CAMERA_KINDS, ROLES, camera_role
from travdata.io.features import camera_feature
from travdata.schemas import load_config

TIME_SOURCES = ("header", "log")
"""header: each message's header stamp (log time for messages without one); log: the recorder's time."""

CAMERA_NAME = re.compile(r"^[a-z0-9_]+$")
"""A camera's name: its feature is observation.images.<name>."""
CAMERA_PREFIX = "cameras."
"""Cameras of the `cameras` block appear in plans and summaries as `cameras.<name>` (roles keep their names)."""


@dataclass(frozen=True)
class RoleMapping:
    """Where one role's data comes from and how stale it may get."""

    topics: tuple[str, ...]
    required: bool = False
    max_staleness_s: float | None = 0.1
    enabled: bool = True
    info: str | None = None
    """Image roles only: the camera's sensor_msgs/CameraInfo topic; its intrinsics go into the feature's
    metadata when the log has it (a log without it converts, without intrinsics)."""


@dataclass(frozen=True)
class CameraMapping:
    """One camera of the `cameras` block: an image source beside the color and depth roles."""

    kind: str
    """One of CAMERA_KINDS (travdata.io.decode.roles)."""
    source: RoleMapping
    """Its topics, required, max_staleness_s, enabled and info, as for a role."""


@dataclass(frozen=True)
class ImageSource:
    """One active camera as the planner and writer see it, from an image role or the `cameras` block."""

    key: str
    """The role ('color', 'depth') or 'cameras.<name>': how plans, clocks and drop reasons name it."""
    kind: str
    """rgb or depth."""
    feature: str
    """Its dataset feature: features.RGB, features.DEPTH or features.camera_feature(name)."""
    info: str | None
    """Its CameraInfo topic, if mapped."""

    @property
    def decode_role(self) -> str:
        """The camera role whose decoders read this camera's images (travdata.io.decode.roles)."""
        return camera_role(self.kind)


@dataclass(frozen=True)
class TopicMapping:
    """The full mapping for one conversion."""

    name: str
    roles: dict[str, RoleMapping] = field(default_factory=dict)
    cameras: dict[str, CameraMapping] = field(default_factory=dict)
    """Cameras beyond the color and depth roles: name -> camera; feature observation.images.<name>."""
    time_source: str = "header"
    """'header' (message stamps; log time for messages without a header) or 'log'."""
    gap_s: float = 1.0
    """A silence longer than this on every mapped topic starts a new episode."""
    min_episode_frames: int = 2

    def __post_init__(self) -> None:
        problems = mapping_problems(self.roles, self.time_source, self.gap_s, self.min_episode_frames,
                                    self.cameras)
        if problems:
            raise ConfigError(f"mapping {self.name}: {'; '.join(problems)}")

    def active_roles(self) -> dict[str, RoleMapping]:
        """Enabled roles in ROLES order."""
        return {r: self.roles[r] for r in ROLES if r in self.roles and self.roles[r].enabled}

    def active_sources(self) -> dict[str, RoleMapping]:
        """Enabled roles (ROLES order), then enabled cameras as `cameras.<name>` (mapping order)."""
        cams = {CAMERA_PREFIX + n: c.source for n, c in self.cameras.items() if c.source.enabled}
        return {**self.active_roles(), **cams}

    def image_sources(self) -> dict[str, ImageSource]:
        """Every enabled camera, the color and depth roles first: key -> ImageSource."""
        out = {r: ImageSource(r, ROLES[r].camera_kind, ROLES[r].features[0].key, m.info)
               for r, m in self.active_roles().items() if ROLES[r].camera_kind is not None}
        for name, cam in self.cameras.items():
            if cam.source.enabled:
                key = CAMERA_PREFIX + name
                out[key] = ImageSource(key, cam.kind, camera_feature(name), cam.source.info)
        return out

    def interpolation(self, key: str) -> str:
        """How the role or camera `key` is resampled (cameras: nearest frame)."""
        return "nearest" if key.startswith(CAMERA_PREFIX) else ROLES[key].interpolation

    def to_dict(self) -> dict[str, Any]:
        """JSON/YAML-ready form, recorded in the dataset's metadata."""
        return {
            "name": self.name,
            "time_source": self.time_source,
            "gap_s": self.gap_s,
            "min_episode_frames": self.min_episode_frames,
            "roles": {
                r: {"topics": list(m.topics), "required": m.required, "max_staleness_s": m.max_staleness_s,
                    "enabled": m.enabled, "interpolation": ROLES[r].interpolation,
                    **({"info": m.info} if ROLES[r].camera_kind is not None else {})}
                for r, m in self.roles.items()
            },
            "cameras": {
                n: {"kind": c.kind, "feature": camera_feature(n), "topics": list(c.source.topics),
                    "info": c.source.info, "required": c.source.required,
                    "max_staleness_s": c.source.max_staleness_s, "enabled": c.source.enabled,
                    "interpolation": "nearest"}
                for n, c in self.cameras.items()
            },
        }


def _positive_seconds(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value) and value > 0


def mapping_problems(roles: Mapping[str, RoleMapping], time_source: str, gap_s: float,
                     min_episode_frames: int, cameras: Mapping[str, CameraMapping] | None = None) -> list[str]:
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
    sources = [(f"role {r!r}", r, m) for r, m in roles.items()]
    sources += [(f"camera {n!r}", f"camera {n}", c.source) for n, c in (cameras or {}).items()]
    for label, owner, m in sources:
        limit = m.max_staleness_s
        if limit is not None and not _positive_seconds(limit):
            problems.append(f"{label}: max_staleness_s must be a finite number of seconds > 0 or null "
                            f"(no limit), not {limit!r}")
        if m.enabled and not m.topics:
            problems.append(f"{label} is enabled but names no topics")
        if m.info is not None and owner in ROLES and ROLES[owner].camera_kind is None:
            problems.append(f"{label}: info (a CameraInfo topic) belongs to cameras and the color and depth "
                            "roles only")
        if m.enabled:
            for topic in dict.fromkeys((*m.topics, *((m.info,) if m.info else ()))):
                owners.setdefault(topic, []).append(owner)
    problems += _camera_problems(roles, cameras or {})
    for topic, owning in owners.items():
        if len(owning) > 1:
            problems.append(f"topic {topic} is mapped to roles {', '.join(owning)}; a topic feeds one role, so "
                            f"remove it from all but one (or disable the others with enabled: false)")
    return problems


def _camera_problems(roles: Mapping[str, RoleMapping], cameras: Mapping[str, CameraMapping]) -> list[str]:
    """Names, kinds and feature collisions of the `cameras` block."""
    problems = []
    taken = {ROLES[r].features[0].key: f"the {r} role" for r, m in roles.items()
             if r in ROLES and ROLES[r].camera_kind is not None and m.enabled}
    for name, cam in cameras.items():
        if not isinstance(name, str) or not CAMERA_NAME.match(name):
            problems.append(f"camera name {name!r} must be lower-case letters, digits and _ (it names the "
                            "feature observation.images.<name>)")
            continue
        if cam.kind not in CAMERA_KINDS:
            problems.append(f"camera {name!r}: kind must be one of {', '.join(CAMERA_KINDS)}, not {cam.kind!r}")
        feature = camera_feature(name)
        if cam.source.enabled and feature in taken:
            problems.append(f"camera {name!r} would write {feature}, which {taken[feature]} writes; rename the "
                            "camera, or disable that role (enabled: false)")
    return problems


GO1 = TopicMapping(
    name="go1",
    roles={
        "color": RoleMapping(("/camera/color/image_raw", "/camera/color/image_raw/compressed"), True, 0.1,
                             info="/camera/color/camera_info"),
        "depth": RoleMapping(("/camera/depth/image_rect_raw", "/camera/depth/image_rect_raw/compressedDepth"),
                             True, 0.1, info="/camera/depth/camera_info"),
        "odometry": RoleMapping(("/odom",), True, 0.1),
        "command": RoleMapping(("/cmd_vel",), True, 1.0),
        "goal": RoleMapping(("/goal_pose",), False, None),
        "imu": RoleMapping(("/imu/data",), False, 0.05),
        "joints": RoleMapping(("/joint_states",), False, 0.1),
        "locomotion_state": RoleMapping(("/locomotion/state",), False, 0.1),
        "ground_truth": RoleMapping(("/ground_truth",), False, 0.1),
    },
)
"""A Unitree Go1 with a RealSense, as the paper's robot publishes; simulated runs use the same topics. The
cameras' CameraInfo topics are read when a log has them (intrinsics in the features' metadata)."""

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
            info=override.get("info", current.info),
        )
    cameras = dict(base.cameras)
    for name, cam in (data.get("cameras") or {}).items():
        cameras[name] = CameraMapping(cam["kind"], RoleMapping(
            topics=tuple(cam["topics"]),
            required=cam.get("required", False),
            max_staleness_s=cam.get("max_staleness_s", 0.1),
            enabled=cam.get("enabled", True),
            info=cam.get("info"),
        ))
    time_source = data.get("time_source", base.time_source)
    gap_s = data.get("gap_s", base.gap_s)
    min_episode_frames = data.get("min_episode_frames", base.min_episode_frames)
    problems = mapping_problems(roles, time_source, gap_s, min_episode_frames, cameras)
    if problems:
        raise ConfigError(f"{where}: {'; '.join(problems)}")
    return TopicMapping(
        name=f"{base.name}+{Path(path).name}",
        roles=roles,
        cameras=cameras,
        time_source=time_source,
        gap_s=float(gap_s),
        min_episode_frames=int(min_episode_frames),
    )


__all__ = [
    "CAMERA_NAME",
    "CAMERA_PREFIX",
    "GO1",
    "PRESETS",
    "TIME_SOURCES",
    "CameraMapping",
    "ImageSource",
    "RoleMapping",
    "TopicMapping",
    "load_mapping",
    "mapping_problems",
]
