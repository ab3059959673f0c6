"""Definitions of travdata's own ROS message types, written into logs so any reader can decode them.

Simulated robots publish the locomotion controller's internal state and ground truth with these types;
real robots may publish `LocomotionState` too when their controller exposes it. The definitions use the
same text in ROS1 and ROS2 (`std_msgs/Header` is resolved per distribution by the reader).
"""

from __future__ import annotations

LOCOMOTION_STATE_TYPE = "travdata_msgs/msg/LocomotionState"
LOCOMOTION_STATE_MSG = """\
std_msgs/Header header
float32[] joint_targets
float32 gait_phase
float32[3] command
"""

GROUND_TRUTH_TYPE = "travdata_msgs/msg/GroundTruth"
GROUND_TRUTH_MSG = """\
std_msgs/Header header
float32 friction
bool on_pool
bool collision
uint32 goals_reached
"""

CUSTOM_MSG_DEFINITIONS: dict[str, str] = {
    LOCOMOTION_STATE_TYPE: LOCOMOTION_STATE_MSG,
    GROUND_TRUTH_TYPE: GROUND_TRUTH_MSG,
}
"""Message type name -> .msg text, for registering in a rosbags typestore before writing or reading."""

TF_MESSAGE_TYPE = "tf2_msgs/msg/TFMessage"
TF_MESSAGE_MSG = """\
geometry_msgs/TransformStamped[] transforms
"""

ROS1_STANDARD_GAPS: dict[str, str] = {TF_MESSAGE_TYPE: TF_MESSAGE_MSG}
"""Standard ROS types that rosbags' ROS1 Noetic typestore lacks but travdata writes (sim logs' /tf, /tf_static).

The text is tf2_msgs/TFMessage as Noetic ships it (md5sum 94810edda583a504dfda3829e70d7eec); ROS2 Humble's
store has the type already. Written logs embed the definition, so readers need no registration to decode it.
"""

__all__ = [
    "CUSTOM_MSG_DEFINITIONS",
    "GROUND_TRUTH_MSG",
    "GROUND_TRUTH_TYPE",
    "LOCOMOTION_STATE_MSG",
    "LOCOMOTION_STATE_TYPE",
    "ROS1_STANDARD_GAPS",
    "TF_MESSAGE_MSG",
    "TF_MESSAGE_TYPE",
]
