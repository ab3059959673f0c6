"""rosbags typestores preloaded with the standard ROS messages and travdata's own types."""

from __future__ import annotations

from functools import cache

from rosbags.typesys import Stores, get_types_from_msg, get_typestore
from rosbags.typesys.store import Typestore

from travdata.io.msgs import CUSTOM_MSG_DEFINITIONS


@cache
def default_typestore(ros1: bool) -> Typestore:
    """ROS1 Noetic or ROS2 Humble types plus travdata_msgs, for logs that embed no definitions and for writing."""
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    for name, text in CUSTOM_MSG_DEFINITIONS.items():
        store.register(get_types_from_msg(text, name))
    return store


__all__ = ["default_typestore"]
