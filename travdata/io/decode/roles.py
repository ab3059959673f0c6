"""The role table: what each topic role reads, how it is resampled and which dataset features it writes.

A role is what a topic means to the dataset ("odometry", "imu", ...); its `RoleSpec` says, in one place, which
message types can fill it and which decoder reads each, the record the decoders return, how the role is
resampled onto the frame grid, the features it writes (names, dtype, component names) and how one decoded
record becomes those features' values. The mapping (role names, interpolation), the frame planner (decoders,
extraction) and the dataset's feature declarations (travdata.io.convert.dataset_features) all read this table, so
adding a role is one entry here, its decoder and record, and its entry in schemas/topic_mapping.schema.json
(tests/io/test_roles.py checks the schema offers exactly these roles).

The table sits in `decode` because `decoder_for(role, msgtype)`, which the planner calls once per topic so that
an unsupported pairing fails before any message is read, is a lookup in it: a table above `decode` would have
to import the decoders while `decode` re-exports `decoder_for` from it, a cycle. It holds no LeRobot code, only
the feature declarations as data.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any

import numpy as np

from travdata.errors import ConfigError, CorruptLogError, FeatureSpecError, UnknownMessageTypeError
from travdata.io import features as F
from travdata.io.decode.actions import decode_joint_state_action, decode_multi_array_action
from travdata.io.decode.images import decode_color, decode_depth_m
from travdata.io.decode.motion import (
    decode_odometry,
    decode_point_goal,
    decode_pose_goal,
    decode_twist,
    decode_twist_stamped,
)
from travdata.io.decode.records import (
    ActionSample,
    GoalSample,
    GroundTruthSample,
    ImuSample,
    JointStateSample,
    LocomotionStateSample,
    OdometrySample,
    TwistSample,
)
from travdata.io.decode.registry import Decoder, normalize_msgtype
from travdata.io.decode.sensors import (
    decode_ground_truth,
    decode_imu,
    decode_joint_state,
    decode_locomotion_state,
)

Extract = Callable[[Any, Any, str], dict[str, np.ndarray]]
"""(record, the first record on the topic, where) -> feature -> (width,) float64 values of one message.

`where` (file, topic, time) starts the message of a CorruptLogError, raised when a record does not fit the
first one (a joint missing, an action of another length)."""

INTERPOLATIONS = ("nearest", "linear", "hold")
"""How a role is resampled (travdata.io.convert.resample): nearest frame (images), linear between the bracketing
samples, or hold the last value at or before the frame."""
CAMERA_KINDS = ("rgb", "depth")
"""rgb: a colour camera (uint8 video); depth: a depth camera (metres, stored as --depth-format says)."""
IMAGE_NAMES = ("height", "width", "channels")
"""The axis names of every image feature."""


@dataclass(frozen=True)
class RoleFeature:
    """One dataset feature a role writes: float32 (width,) for a vector, an image for a camera role."""

    key: str
    """Its name, a constant of travdata.io.features."""
    names: tuple[str, ...] = ()
    """Fixed component names (the feature's shape is (len(names),)); empty when the stream names them."""
    names_from: str | None = None
    """Stream-named features: the role whose first message names the components (a JointState's joints);
    used when that role is in the log and names as many components as this feature has."""
    unnamed: str = ""
    """Stream-named features: otherwise the components are f"{unnamed}{i}"."""
    dtype: str = "float32"
    """LeRobot dtype: float32 for vectors; "video" for images (a depth image may be stored as "image" instead,
    as travdata.io.convert.dataset_features.DepthStorage says)."""
    angular: tuple[int, ...] = ()
    """Components that are angles: linear interpolation goes the short way round the circle."""
    unit_norm: bool = False
    """Renormalised to unit length after linear interpolation (a quaternion)."""

    def __post_init__(self) -> None:
        where = f"feature {self.key!r}"
        if not self.key or not isinstance(self.key, str):
            raise FeatureSpecError(f"a role's feature needs a name, not {self.key!r}")
        if self.dtype == "float32":
            if bool(self.names) == (self.names_from is not None):
                raise FeatureSpecError(f"{where}: give either fixed component names or names_from, not both or "
                                       "neither")
            if self.names_from is not None and not self.unnamed:
                raise FeatureSpecError(f"{where}: a stream-named feature needs an `unnamed` prefix")
            bad = [i for i in self.angular if not 0 <= i < len(self.names)]
            if bad:
                raise FeatureSpecError(f"{where}: angular components {bad} are outside its {len(self.names)}")
        elif self.dtype == "video":
            if self.names != IMAGE_NAMES or self.names_from is not None or self.angular or self.unit_norm:
                raise FeatureSpecError(f"{where}: an image feature has the names {IMAGE_NAMES} and nothing else")
        else:
            raise FeatureSpecError(f"{where}: dtype must be float32 (a vector) or video (an image), not "
                                   f"{self.dtype!r}")

    def component_names(self, width: int, named: Mapping[str, tuple[str, ...]]) -> list[str]:
        """The names of this feature's `width` components; `named` maps roles in the log to the component names
        of their first message (for `names_from`)."""
        if self.names:
            return list(self.names)
        names = named.get(self.names_from or "", ())
        return list(names) if names and len(names) == width else [f"{self.unnamed}{i}" for i in range(width)]


@dataclass(frozen=True)
class RoleSpec:
    """One role: the message types it accepts and their decoders, its resampling, its features, its extraction."""

    name: str
    """The role's name in topic mappings."""
    decoders: Mapping[str, Decoder]
    """Message type in "pkg/msg/Type" spelling -> the decoder for messages of that type."""
    interpolation: str
    """One of INTERPOLATIONS."""
    features: tuple[RoleFeature, ...]
    """The features it writes, in dataset order."""
    record: type | None = None
    """The record class its decoders return; None for camera roles (their decoders return image arrays)."""
    extract: Extract | None = None
    """Record -> feature values; None for camera roles, whose frames are decoded in the second pass."""
    camera_kind: str | None = None
    """Camera roles: the kind of camera (CAMERA_KINDS) whose images these decoders read."""
    named: bool = False
    """Its records carry component names (`.names`); the first message's names label stream-named features."""

    def __post_init__(self) -> None:
        where = f"role {self.name!r}"
        if self.interpolation not in INTERPOLATIONS:
            raise FeatureSpecError(f"{where}: interpolation must be one of {', '.join(INTERPOLATIONS)}, not "
                                   f"{self.interpolation!r}")
        if not self.decoders:
            raise FeatureSpecError(f"{where} accepts no message type")
        spelled = [t for t in self.decoders if normalize_msgtype(t) != t]
        if spelled:
            raise FeatureSpecError(f"{where}: spell message types pkg/msg/Type, not {spelled}")
        if not self.features or len({f.key for f in self.features}) != len(self.features):
            raise FeatureSpecError(f"{where} needs one or more features, each named once")
        image = self.camera_kind is not None
        if image and self.camera_kind not in CAMERA_KINDS:
            raise FeatureSpecError(f"{where}: camera_kind must be one of {', '.join(CAMERA_KINDS)}")
        if image != (self.extract is None) or image != (self.record is None):
            raise FeatureSpecError(f"{where}: a camera role has a camera_kind and no record or extract; any other "
                                   "role has a record and an extract")
        if image != all(f.dtype == "video" for f in self.features) or (image and len(self.features) != 1):
            raise FeatureSpecError(f"{where}: a camera role writes one image feature, any other role vectors")
        object.__setattr__(self, "decoders", MappingProxyType(dict(self.decoders)))

    @property
    def feature_keys(self) -> tuple[str, ...]:
        """The names of its features, in order."""
        return tuple(f.key for f in self.features)


def _vector(*values: float) -> np.ndarray:
    return np.array(values, dtype=np.float64)


def _odometry(r: OdometrySample, _first: OdometrySample, _where: str) -> dict[str, np.ndarray]:
    return {F.VELOCITY: _vector(r.vx, r.vy, r.yaw_rate), F.POSE: _vector(r.x, r.y, r.yaw)}


def _command(r: TwistSample, _first: TwistSample, _where: str) -> dict[str, np.ndarray]:
    return {F.ACTION: _vector(r.vx, r.vy, r.yaw_rate)}


def _goal(r: GoalSample, _first: GoalSample, _where: str) -> dict[str, np.ndarray]:
    return {F.GOAL: _vector(r.x, r.y)}


def _imu(r: ImuSample, _first: ImuSample, _where: str) -> dict[str, np.ndarray]:
    return {F.IMU_ORIENTATION: np.asarray(r.orientation_xyzw, dtype=np.float64),
            F.IMU_ANGULAR_VELOCITY: np.asarray(r.angular_velocity, dtype=np.float64),
            F.IMU_LINEAR_ACCELERATION: np.asarray(r.linear_acceleration, dtype=np.float64)}


def _joints(r: JointStateSample, first: JointStateSample, where: str) -> dict[str, np.ndarray]:
    """Positions and velocities in the joint order of the topic's first message (NaN where one is empty)."""
    names = first.names
    n = len(names)
    if r.names != names:
        index = {name: i for i, name in enumerate(r.names)}
        missing = [nm for nm in names if nm not in index]
        if missing:
            raise CorruptLogError(f"{where}: joint_states lacks joints {missing} that earlier messages had")
        order = np.array([index[nm] for nm in names], dtype=np.int64)
    else:
        order = np.arange(n)

    def pick(values: np.ndarray) -> np.ndarray:
        return np.asarray(values, dtype=np.float64)[order] if len(values) else np.full(n, np.nan)

    return {F.JOINT_POSITION: pick(r.position), F.JOINT_VELOCITY: pick(r.velocity)}


def _locomotion(r: LocomotionStateSample, _first: LocomotionStateSample, _where: str) -> dict[str, np.ndarray]:
    return {F.LOCO_JOINT_TARGETS: np.asarray(r.joint_targets, dtype=np.float64),
            F.LOCO_GAIT_PHASE: _vector(r.gait_phase)}


def _ground_truth(r: GroundTruthSample, _first: GroundTruthSample, _where: str) -> dict[str, np.ndarray]:
    return {F.GT_FRICTION: _vector(r.friction), F.GT_ON_POOL: _vector(float(r.on_pool)),
            F.GT_COLLISION: _vector(float(r.collision))}


def _last_action(r: ActionSample, first: ActionSample, where: str) -> dict[str, np.ndarray]:
    """The action in the component order of the topic's first message; a later message with another length, or
    lacking a named component, is a CorruptLogError."""
    values = np.asarray(r.values, dtype=np.float64)
    names = first.names
    if names and r.names != names:
        index = {name: i for i, name in enumerate(r.names)}
        missing = [nm for nm in names if nm not in index]
        if missing:
            raise CorruptLogError(f"{where}: the last action lacks components {missing} that the first message "
                                  "on this topic had")
        values = values[[index[nm] for nm in names]]
    elif values.size != first.values.size:
        raise CorruptLogError(f"{where}: the last action has {values.size} values but the first message on this "
                              f"topic had {first.values.size}; a policy's output keeps its length")
    return {F.LOCO_LAST_ACTION: values}


_IMAGE = "sensor_msgs/msg/Image"
_COMPRESSED = "sensor_msgs/msg/CompressedImage"
_JOINT_STATE = "sensor_msgs/msg/JointState"
_VELOCITY_NAMES = ("vx", "vy", "yaw_rate")


def _table(*specs: RoleSpec) -> Mapping[str, RoleSpec]:
    """The specs by name, checked as a whole: unique names, one role per camera kind, names_from a named role."""
    table = {s.name: s for s in specs}
    problems = []
    if len(table) != len(specs):
        problems.append("two roles share a name")
    kinds = [s.camera_kind for s in specs if s.camera_kind is not None]
    if sorted(kinds) != sorted(CAMERA_KINDS):
        problems.append(f"camera roles must cover {CAMERA_KINDS} once each, not {kinds}")
    keys = [f.key for s in specs for f in s.features]
    if len(set(keys)) != len(keys):
        problems.append("a feature is written by two roles")
    for s in specs:
        for f in s.features:
            source = table.get(f.names_from) if f.names_from is not None else None
            if f.names_from is not None and (source is None or not source.named):
                problems.append(f"feature {f.key}: names_from {f.names_from!r} is no role with named records")
    if problems:
        raise FeatureSpecError(f"role table: {'; '.join(problems)}")
    return MappingProxyType(table)


ROLES: Mapping[str, RoleSpec] = _table(
    RoleSpec("color", {_IMAGE: decode_color, _COMPRESSED: decode_color}, "nearest",
             (RoleFeature(F.RGB, IMAGE_NAMES, dtype="video"),), camera_kind="rgb"),
    RoleSpec("depth", {_IMAGE: decode_depth_m, _COMPRESSED: decode_depth_m}, "nearest",
             (RoleFeature(F.DEPTH, IMAGE_NAMES, dtype="video"),), camera_kind="depth"),
    RoleSpec("odometry", {"nav_msgs/msg/Odometry": decode_odometry}, "linear",
             (RoleFeature(F.VELOCITY, _VELOCITY_NAMES), RoleFeature(F.POSE, ("x", "y", "yaw"), angular=(2,))),
             OdometrySample, _odometry),
    RoleSpec("goal", {"geometry_msgs/msg/PoseStamped": decode_pose_goal,
                      "geometry_msgs/msg/PointStamped": decode_point_goal}, "hold",
             (RoleFeature(F.GOAL, ("x", "y")),), GoalSample, _goal),
    RoleSpec("command", {"geometry_msgs/msg/Twist": decode_twist,
                         "geometry_msgs/msg/TwistStamped": decode_twist_stamped}, "hold",
             (RoleFeature(F.ACTION, _VELOCITY_NAMES),), TwistSample, _command),
    RoleSpec("imu", {"sensor_msgs/msg/Imu": decode_imu}, "linear",
             (RoleFeature(F.IMU_ORIENTATION, ("x", "y", "z", "w"), unit_norm=True),
              RoleFeature(F.IMU_ANGULAR_VELOCITY, ("wx", "wy", "wz")),
              RoleFeature(F.IMU_LINEAR_ACCELERATION, ("ax", "ay", "az"))),
             ImuSample, _imu),
    RoleSpec("joints", {_JOINT_STATE: decode_joint_state}, "linear",
             (RoleFeature(F.JOINT_POSITION, names_from="joints", unnamed="joint_"),
              RoleFeature(F.JOINT_VELOCITY, names_from="joints", unnamed="joint_")),
             JointStateSample, _joints, named=True),
    RoleSpec("locomotion_state", {"travdata_msgs/msg/LocomotionState": decode_locomotion_state}, "hold",
             (RoleFeature(F.LOCO_JOINT_TARGETS, names_from="joints", unnamed="joint_"),
              RoleFeature(F.LOCO_GAIT_PHASE, ("phase",))),
             LocomotionStateSample, _locomotion),
    RoleSpec("ground_truth", {"travdata_msgs/msg/GroundTruth": decode_ground_truth}, "hold",
             (RoleFeature(F.GT_FRICTION, ("mu",)), RoleFeature(F.GT_ON_POOL, ("on_pool",)),
              RoleFeature(F.GT_COLLISION, ("collision",))),
             GroundTruthSample, _ground_truth),
    RoleSpec("last_action", {"std_msgs/msg/Float32MultiArray": decode_multi_array_action,
                             "std_msgs/msg/Float64MultiArray": decode_multi_array_action,
                             _JOINT_STATE: decode_joint_state_action}, "hold",
             (RoleFeature(F.LOCO_LAST_ACTION, names_from="last_action", unnamed="action_"),),
             ActionSample, _last_action, named=True),
)
"""Every role a topic mapping may assign, in the order plans, summaries and the dataset's features list them
(goal before command keeps the feature order datasets had before the table: observation.goal, then action).
`last_action` (the locomotion policy's previous output) is in no preset: a mapping file enables it by naming
its topic, e.g. `last_action: {topics: [/locomotion/last_action]}`."""


def role_spec(role: str) -> RoleSpec:
    """The spec of `role`; ConfigError naming the known roles when there is none."""
    try:
        return ROLES[role]
    except KeyError:
        raise ConfigError(f"unknown topic role {role!r}; known roles: {', '.join(ROLES)}") from None


def camera_role(kind: str) -> str:
    """The role whose decoders read images of a camera of `kind` (CAMERA_KINDS)."""
    for name, spec in ROLES.items():
        if spec.camera_kind == kind:
            return name
    raise ConfigError(f"unknown camera kind {kind!r}; known: {', '.join(CAMERA_KINDS)}")


def supported_types(role: str) -> tuple[str, ...]:
    """Return the message types (ROS2 spelling) that can fill a role."""
    return tuple(role_spec(role).decoders)


def decoder_for(role: str, msgtype: str) -> Decoder:
    """Return the function that decodes messages of `msgtype` for `role`.

    `msgtype` may be spelled "pkg/msg/Type" or "pkg/Type". Raises `UnknownMessageTypeError` naming the
    role, the type and the types the role supports; `ConfigError` for an unknown role.
    """
    table = role_spec(role).decoders
    try:
        return table[normalize_msgtype(msgtype)]
    except KeyError:
        raise UnknownMessageTypeError(
            f"no decoder for message type {msgtype!r} in role {role!r}; "
            f"{role!r} supports: {', '.join(table)}. Map the topic to a role its type fits, "
            "or convert it to a supported type before recording"
        ) from None


__all__ = [
    "CAMERA_KINDS",
    "IMAGE_NAMES",
    "INTERPOLATIONS",
    "ROLES",
    "Extract",
    "RoleFeature",
    "RoleSpec",
    "camera_role",
    "decoder_for",
    "role_spec",
    "supported_types",
]
