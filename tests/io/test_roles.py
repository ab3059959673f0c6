"""The role table (travdata.io.decode.roles): every role's decoders, records, interpolation and features.

Messages come from logs written with travdata's writers (the sample log, raw and compressed, plus an MCAP of the
types the sample log does not publish), read back through travdata's reader; the dataset is converted with the
converter and read back with LeRobot's loader, and its features are compared with the table's.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from convert_helpers import convert, load
from travdata.schemas import load_schema

from travdata.errors import ConfigError, CorruptLogError, FeatureSpecError
from travdata.io import features as F
from travdata.io.convert.convert_plan import plan_frames, read_samples, resolve_topics
from travdata.io.convert.dataset_features import DepthStorage, lerobot_features
from travdata.io.convert.mapping import RoleMapping, TopicMapping, load_mapping
from travdata.io.convert.sample_log import JOINT_NAMES, T0_NS, SampleLogSpec, write_sample_log
from travdata.io.decode import (
    CAMERA_KINDS,
    INTERPOLATIONS,
    ROLES,
    RoleFeature,
    RoleSpec,
    camera_role,
    decode_odometry,
    decoder_for,
    normalize_msgtype,
)
from travdata.io.decode.records import OdometrySample
from travdata.io.logs.log_writer import LogWriter
from travdata.io.logs.open_log import discover_log, open_log

SPEC = SampleLogSpec(duration_s=1.6, width=32, height=16)
ACTION_NAMES = ("a_hip", "a_thigh", "a_calf")
FEATURE_CONSTANTS = {v for k, v in vars(F).items() if k.isupper() and isinstance(v, str)}
LEROBOT_COLUMNS = (F.TIMESTAMP, F.FRAME_INDEX, F.EPISODE_INDEX, F.INDEX, F.TASK_INDEX)

# (role, topic) of every message type the role table accepts, in the logs of the `logs` fixture.
SOURCES = [
    ("color", "/camera/color/image_raw"),
    ("color", "/camera/color/image_raw/compressed"),
    ("depth", "/camera/depth/image_rect_raw"),
    ("depth", "/camera/depth/image_rect_raw/compressedDepth"),
    ("odometry", "/odom"),
    ("goal", "/goal_pose"),
    ("goal", "/extra/goal_point"),
    ("command", "/cmd_vel"),
    ("command", "/extra/cmd_stamped"),
    ("imu", "/imu/data"),
    ("joints", "/joint_states"),
    ("locomotion_state", "/locomotion/state"),
    ("ground_truth", "/ground_truth"),
    ("last_action", "/extra/action32"),
    ("last_action", "/extra/action64"),
    ("last_action", "/extra/action_js"),
]


def _write_extras(path: Path) -> Path:
    """One MCAP with a message of each type the sample log does not publish, stamped like the sample log."""
    with LogWriter(path, "mcap") as w:
        for k in range(int(SPEC.duration_s * 50)):
            stamp = T0_NS + k * 20_000_000
            values = 0.1 * k + np.arange(len(ACTION_NAMES), dtype=np.float64)
            vec = w.msg("geometry_msgs/msg/Vector3", x=0.1, y=0.0, z=0.2)
            w.write("/extra/cmd_stamped", "geometry_msgs/msg/TwistStamped", stamp,
                    w.msg("geometry_msgs/msg/TwistStamped", header=w.header(stamp, "base"),
                          twist=w.msg("geometry_msgs/msg/Twist", linear=vec, angular=vec)))
            w.write("/extra/goal_point", "geometry_msgs/msg/PointStamped", stamp,
                    w.msg("geometry_msgs/msg/PointStamped", header=w.header(stamp, "odom"),
                          point=w.msg("geometry_msgs/msg/Point", x=3.0, y=1.0, z=0.0)))
            for topic, msgtype, dtype in (("/extra/action32", "std_msgs/msg/Float32MultiArray", np.float32),
                                          ("/extra/action64", "std_msgs/msg/Float64MultiArray", np.float64)):
                layout = w.msg("std_msgs/msg/MultiArrayLayout", dim=[], data_offset=0)
                w.write(topic, msgtype, stamp, w.msg(msgtype, layout=layout, data=values.astype(dtype)))
            w.write("/extra/action_js", "sensor_msgs/msg/JointState", stamp,
                    w.msg("sensor_msgs/msg/JointState", header=w.header(stamp, "base"), name=list(ACTION_NAMES),
                          position=values, velocity=np.zeros(0), effort=np.zeros(0)))
    return path


@pytest.fixture(scope="module")
def logs(tmp_path_factory) -> list[Path]:
    tmp = tmp_path_factory.mktemp("roles")
    return [write_sample_log(tmp / "raw.mcap", "mcap", SPEC),
            write_sample_log(tmp / "compressed.mcap", "mcap", SampleLogSpec(duration_s=0.5, width=32, height=16,
                                                                            compressed_images=True)),
            _write_extras(tmp / "extras.mcap")]


@pytest.fixture(scope="module")
def first_messages(logs) -> dict[str, tuple[str, object]]:
    """Topic -> (message type, the first deserialised message on it)."""
    out: dict[str, tuple[str, object]] = {}
    for path in logs:
        with open_log(discover_log(path)) as reader:
            wanted = {t for _r, t in SOURCES} & set(reader.topics())
            for msg in reader.messages(sorted(wanted)):
                out.setdefault(msg.topic, (normalize_msgtype(msg.msgtype), msg.decode()))
    return out


# --- the table ----------------------------------------------------------------------------------------------


def test_the_sources_cover_every_message_type_of_every_role(first_messages) -> None:
    covered = {(role, first_messages[topic][0]) for role, topic in SOURCES}
    assert covered == {(name, t) for name, spec in ROLES.items() for t in spec.decoders}


@pytest.mark.parametrize(("role", "topic"), SOURCES, ids=[f"{r}-{t}" for r, t in SOURCES])
def test_each_message_type_decodes_into_the_roles_record_and_features(role, topic, first_messages) -> None:
    spec = ROLES[role]
    msgtype, message = first_messages[topic]
    decoder = decoder_for(role, msgtype)
    assert decoder is spec.decoders[msgtype] is decoder_for(role, msgtype.replace("/msg/", "/"))
    record = decoder(message)
    if spec.camera_kind is not None:  # camera roles: an image, its features filled in the second pass
        assert isinstance(record, np.ndarray) and record.shape[:2] == (SPEC.height, SPEC.width)
        return
    assert isinstance(record, spec.record)
    values = spec.extract(record, record, f"{topic} at 0")
    assert tuple(values) == spec.feature_keys
    for feature in spec.features:
        value = values[feature.key]
        assert value.dtype == np.float64 and value.ndim == 1
        assert np.isfinite(value).all(), feature.key
        if feature.names:
            assert value.shape == (len(feature.names),), feature.key


@pytest.mark.parametrize("role", list(ROLES))
def test_every_role_resamples_by_a_known_mode_and_writes_named_features(role) -> None:
    spec = ROLES[role]
    assert spec.name == role and spec.interpolation in INTERPOLATIONS
    assert set(spec.feature_keys) <= FEATURE_CONSTANTS
    if spec.camera_kind is not None:
        assert spec.interpolation == "nearest" and camera_role(spec.camera_kind) == role


def test_the_mapping_schema_offers_exactly_the_tables_roles_and_camera_kinds() -> None:
    schema = load_schema("topic_mapping")
    roles = schema["properties"]["roles"]["properties"]
    assert set(roles) == set(ROLES)
    image = {name for name, entry in roles.items() if entry["$ref"] == "#/$defs/image_role"}
    assert image == {name for name, spec in ROLES.items() if spec.camera_kind is not None}
    assert tuple(schema["$defs"]["camera"]["properties"]["kind"]["enum"]) == CAMERA_KINDS


def test_no_feature_is_written_by_two_roles() -> None:
    keys = [key for spec in ROLES.values() for key in spec.feature_keys]
    assert len(keys) == len(set(keys))


@pytest.mark.parametrize("kind", CAMERA_KINDS)
def test_a_camera_of_each_kind_reads_through_its_camera_role(kind, tmp_path: Path) -> None:
    path = tmp_path / "cameras.yaml"
    path.write_text(f"cameras:\n  extra: {{kind: {kind}, topics: [/extra/image]}}\n")
    source = load_mapping(path=path).image_sources()["cameras.extra"]
    assert source.decode_role == camera_role(kind) and ROLES[source.decode_role].camera_kind == kind
    assert source.feature == F.camera_feature("extra")


def test_an_unknown_camera_kind_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match=r"unknown camera kind 'thermal'; known: rgb, depth"):
        camera_role("thermal")


def _spec(**change) -> RoleSpec:
    fields = {"name": "test", "decoders": {"nav_msgs/msg/Odometry": decode_odometry}, "interpolation": "linear",
              "features": (RoleFeature(F.POSE, ("x", "y", "yaw")),), "record": OdometrySample,
              "extract": lambda r, first, where: {F.POSE: np.zeros(3)}}
    return RoleSpec(**{**fields, **change})


def test_a_well_formed_spec_is_built_and_its_decoders_are_read_only() -> None:
    spec = _spec()
    with pytest.raises(TypeError):
        spec.decoders["x/msg/Y"] = decode_odometry  # type: ignore[index]


@pytest.mark.parametrize(("change", "fragment"), [
    ({"interpolation": "cubic"}, "interpolation must be one of nearest, linear, hold"),
    ({"decoders": {}}, "accepts no message type"),
    ({"decoders": {"nav_msgs/Odometry": decode_odometry}}, "spell message types pkg/msg/Type"),
    ({"features": ()}, "one or more features"),
    ({"features": (RoleFeature(F.POSE, ("x",)), RoleFeature(F.POSE, ("y",)))}, "each named once"),
    ({"camera_kind": "rgb"}, "a camera role has a camera_kind and no record or extract"),
    ({"camera_kind": "thermal", "record": None, "extract": None}, "camera_kind must be one of rgb, depth"),
    ({"record": None}, "any other role has a record and an extract"),
], ids=["interpolation", "no-types", "ros1-spelling", "no-features", "feature-twice", "camera-with-extract",
        "camera-kind", "no-record"])
def test_a_malformed_spec_is_refused(change, fragment) -> None:
    with pytest.raises(FeatureSpecError, match=fragment):
        _spec(**change)


@pytest.mark.parametrize(("kwargs", "fragment"), [
    ({"names": ("x",), "names_from": "joints", "unnamed": "j_"}, "either fixed component names or names_from"),
    ({}, "either fixed component names or names_from"),
    ({"names_from": "joints"}, "needs an `unnamed` prefix"),
    ({"names": ("x", "y"), "angular": (2,)}, r"angular components \[2\] are outside"),
    ({"names": ("x",), "dtype": "video"}, "an image feature has the names"),
    ({"names": ("x",), "dtype": "int64"}, "dtype must be float32"),
], ids=["both", "neither", "no-prefix", "angular", "image-names", "dtype"])
def test_a_malformed_feature_is_refused(kwargs, fragment) -> None:
    with pytest.raises(FeatureSpecError, match=fragment):
        RoleFeature(F.POSE, **kwargs)


# --- extraction keeps the first message's component order ------------------------------------------------


def test_joints_come_in_the_first_messages_order_and_a_missing_one_is_refused(first_messages) -> None:
    spec = ROLES["joints"]
    first = spec.decoders["sensor_msgs/msg/JointState"](first_messages["/joint_states"][1])
    flipped = type(first)(first.stamp_ns, first.names[::-1], first.position[::-1], first.velocity[::-1],
                          first.effort[::-1])
    np.testing.assert_array_equal(spec.extract(flipped, first, "w")[F.JOINT_POSITION], first.position)
    short = type(first)(first.stamp_ns, first.names[1:], first.position[1:], first.velocity[1:], first.effort[1:])
    with pytest.raises(CorruptLogError, match=rf"w: joint_states lacks joints \['{first.names[0]}'\]"):
        spec.extract(short, first, "w")


# --- the dataset's features are the table's ---------------------------------------------------------------


@pytest.fixture(scope="module")
def dataset(logs, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("roles_ds")
    folder = tmp / "run"
    folder.mkdir()
    (folder / "robot.mcap").symlink_to(logs[0])
    (folder / "extras.mcap").symlink_to(logs[2])
    mapping = tmp / "mapping.yaml"
    mapping.write_text("roles:\n  last_action: {topics: [/extra/action_js], max_staleness_s: 0.1}\n")
    out = tmp / "ds"
    convert([folder], out, mapping=load_mapping(path=mapping))
    return load(out)


STREAM_NAMES = {F.JOINT_POSITION: JOINT_NAMES, F.JOINT_VELOCITY: JOINT_NAMES, F.LOCO_JOINT_TARGETS: JOINT_NAMES,
                F.LOCO_LAST_ACTION: ACTION_NAMES}
"""The component names the log's first messages give the stream-named features."""


@pytest.mark.parametrize("role", list(ROLES))
def test_a_roles_features_in_the_dataset_are_its_specs(role, dataset) -> None:
    features = dataset.meta.features
    for feature in ROLES[role].features:
        got = features[feature.key]
        assert got["dtype"] == feature.dtype
        assert list(got["names"]) == list(feature.names or STREAM_NAMES[feature.key])
        if feature.dtype == "float32":
            assert tuple(got["shape"]) == (len(got["names"]),)
        else:
            assert tuple(got["shape"]) == (SPEC.height, SPEC.width, 3 if ROLES[role].camera_kind == "rgb" else 1)


def test_the_dataset_lists_the_roles_features_in_table_order(dataset) -> None:
    written = [k for k in dataset.meta.features if k not in (*LEROBOT_COLUMNS, F.STATE)]
    assert written == [key for spec in ROLES.values() for key in spec.feature_keys]


def _write_turning(path: Path) -> Path:
    """Odometry and IMU at 2 Hz: the yaw jumps across +-pi and the orientation turns 90 degrees each message."""
    with LogWriter(path, "mcap") as w:
        for k in range(6):
            stamp = T0_NS + k * 500_000_000
            yaw = 3.0 if k % 2 == 0 else -3.0
            half = np.pi / 4 * (k % 2)
            flat = w.msg("geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=np.sin(yaw / 2), w=np.cos(yaw / 2))
            pose = w.msg("geometry_msgs/msg/PoseWithCovariance", covariance=np.zeros(36), pose=w.msg(
                "geometry_msgs/msg/Pose", position=w.msg("geometry_msgs/msg/Point", x=0.0, y=0.0, z=0.0),
                orientation=flat))
            still = w.msg("geometry_msgs/msg/Vector3", x=0.0, y=0.0, z=0.0)
            twist = w.msg("geometry_msgs/msg/TwistWithCovariance", covariance=np.zeros(36),
                          twist=w.msg("geometry_msgs/msg/Twist", linear=still, angular=still))
            w.write("/odom", "nav_msgs/msg/Odometry", stamp, w.msg(
                "nav_msgs/msg/Odometry", header=w.header(stamp, "odom"), child_frame_id="base", pose=pose,
                twist=twist))
            w.write("/imu", "sensor_msgs/msg/Imu", stamp, w.msg(
                "sensor_msgs/msg/Imu", header=w.header(stamp, "imu"), orientation=w.msg(
                    "geometry_msgs/msg/Quaternion", x=0.0, y=0.0, z=np.sin(half), w=np.cos(half)),
                orientation_covariance=np.zeros(9), angular_velocity=still, angular_velocity_covariance=np.zeros(9),
                linear_acceleration=still, linear_acceleration_covariance=np.zeros(9)))
    return path


def test_linear_features_interpolate_angles_round_the_circle_and_stay_unit_length(tmp_path: Path) -> None:
    mapping = TopicMapping("turning", roles={"odometry": RoleMapping(("/odom",), True, None),
                                             "imu": RoleMapping(("/imu",), True, None)})
    with open_log(discover_log(_write_turning(tmp_path / "turning.mcap"))) as reader:
        plan = plan_frames(read_samples(reader, resolve_topics(reader, mapping), mapping), mapping, fps=4.0)
    midway = (plan.frame_ns - T0_NS) % 500_000_000 != 0  # frames half-way between two messages
    assert midway.sum() >= 4
    yaw = plan.roles["odometry"].frame_values[F.POSE][midway, 2]
    np.testing.assert_allclose(np.abs(yaw), np.pi, atol=1e-9)  # the short way across the wrap, not through 0
    quaternion = plan.roles["imu"].frame_values[F.IMU_ORIENTATION]
    np.testing.assert_allclose(np.linalg.norm(quaternion, axis=1), 1.0, atol=1e-12)


def test_locomotion_targets_are_numbered_when_the_log_has_no_joints(logs) -> None:
    mapping = load_mapping()
    mapping = type(mapping)(mapping.name, {r: m for r, m in mapping.roles.items() if r != "joints"})
    with open_log(discover_log(logs[0])) as reader:
        samples = read_samples(reader, resolve_topics(reader, mapping), mapping)
    features = lerobot_features(samples.roles, DepthStorage())
    assert F.JOINT_POSITION not in features
    assert features[F.LOCO_JOINT_TARGETS]["names"] == [f"joint_{i}" for i in range(len(JOINT_NAMES))]
