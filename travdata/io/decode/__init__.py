"""Decoders from deserialised ROS message objects to numpy arrays and small frozen records.

Pure functions: they take a message object from rosbags (ROS1 or ROS2 typestore), mcap-ros2-support or
mcap-ros1-support and return arrays in SI units or records; they know nothing of files or topics. Pick
a decoder with `decoder_for(role, msgtype)`, a lookup in the role table (`ROLES`, roles.py: each role's message
types and decoders, interpolation, features and extraction). Decoders raise `DecodeError` (a `CorruptLogError`) for
content that is inconsistent or corrupt, and for NaN or infinite values except where a documented
"not provided" policy applies (sensors.py: IMU parts, JointState velocity and effort; actions.py: none); the reader adds
file, topic and time to the message.
"""

from travdata.io.decode.actions import decode_joint_state_action, decode_multi_array_action
from travdata.io.decode.camera_info import CameraInfoSample, decode_camera_info
from travdata.io.decode.compressed_depth import (
    decode_compressed_depth_m,
    encode_compressed_depth,
    is_compressed_depth,
    parse_format,
    quantization_params,
)
from travdata.io.decode.errors import DecodeError
from travdata.io.decode.images import decode_color, decode_depth_m
from travdata.io.decode.motion import (
    decode_odometry,
    decode_point_goal,
    decode_pose_goal,
    decode_twist,
    decode_twist_stamped,
    yaw_from_quaternion,
)
from travdata.io.decode.raw_image import COLOR_ENCODINGS, DEPTH_ENCODINGS, RAW_ENCODINGS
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
from travdata.io.decode.registry import (
    CAMERA_INFO_TYPE,
    Decoder,
    camera_info_decoder,
    msgtype_of,
    normalize_msgtype,
)
from travdata.io.decode.roles import (
    CAMERA_KINDS,
    INTERPOLATIONS,
    ROLES,
    RoleFeature,
    RoleSpec,
    camera_role,
    decoder_for,
    role_spec,
    supported_types,
)
from travdata.io.decode.rvl import decode_rvl, encode_rvl
from travdata.io.decode.sensors import (
    decode_ground_truth,
    decode_imu,
    decode_joint_state,
    decode_locomotion_state,
)
from travdata.io.decode.stamps import stamp_ns

__all__ = [
    "CAMERA_INFO_TYPE",
    "CAMERA_KINDS",
    "COLOR_ENCODINGS",
    "DEPTH_ENCODINGS",
    "INTERPOLATIONS",
    "RAW_ENCODINGS",
    "ROLES",
    "ActionSample",
    "CameraInfoSample",
    "DecodeError",
    "Decoder",
    "GoalSample",
    "GroundTruthSample",
    "ImuSample",
    "JointStateSample",
    "LocomotionStateSample",
    "OdometrySample",
    "RoleFeature",
    "RoleSpec",
    "TwistSample",
    "camera_info_decoder",
    "camera_role",
    "decode_camera_info",
    "decode_color",
    "decode_compressed_depth_m",
    "decode_depth_m",
    "decode_ground_truth",
    "decode_imu",
    "decode_joint_state",
    "decode_joint_state_action",
    "decode_locomotion_state",
    "decode_multi_array_action",
    "decode_odometry",
    "decode_point_goal",
    "decode_pose_goal",
    "decode_rvl",
    "decode_twist",
    "decode_twist_stamped",
    "decoder_for",
    "encode_compressed_depth",
    "encode_rvl",
    "is_compressed_depth",
    "msgtype_of",
    "normalize_msgtype",
    "parse_format",
    "quantization_params",
    "role_spec",
    "stamp_ns",
    "supported_types",
    "yaw_from_quaternion",
]
