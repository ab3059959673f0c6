"""The locomotion policy's output, for the `last_action` role: std_msgs Float32/Float64MultiArray or JointState.

A learned locomotion policy (legged_gym, Isaac Lab, rsl_rl) feeds its previous output back as an observation
("last actions"); a robot that publishes that output lets a converted log carry it. Two message forms are read:

- `std_msgs/Float32MultiArray` or `Float64MultiArray`: the action vector is `data[layout.data_offset:]` in the
  policy's own order; the layout's dimensions are not used otherwise (most publishers leave them empty). No
  header, so the log time is the message time. Components carry no names.
- `sensor_msgs/JointState`: the action is the `position` field, one value per `name` (a policy publishing its
  joint targets); the header stamp times it.

Every value must be finite: NaN or inf raises `DecodeError` naming the component.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from travdata.io.decode.errors import DecodeError
from travdata.io.decode.records import ActionSample
from travdata.io.decode.stamps import stamp_ns


def _finite_vector(values: Any, kind: str, labels: tuple[str, ...] = ()) -> np.ndarray:
    """`values` as a read-only float64 vector; raises `DecodeError` when it is empty, not numeric or not finite."""
    try:
        vector = np.array(values, dtype=np.float64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise DecodeError(f"{kind} is not numeric: {exc}") from exc
    if vector.size == 0:
        raise DecodeError(f"{kind} is empty; the last_action role needs at least one value per message")
    bad = np.flatnonzero(~np.isfinite(vector))
    if bad.size:
        names = labels or tuple(str(i) for i in range(vector.size))
        listed = ", ".join(f"{names[i]}={vector[i]}" for i in bad[:6]) + (", ..." if bad.size > 6 else "")
        raise DecodeError(f"{kind} has non-finite values: {listed}")
    vector.flags.writeable = False
    return vector


def decode_multi_array_action(msg: Any) -> ActionSample:
    """Decode std_msgs/Float32MultiArray or Float64MultiArray into an unnamed action vector (log-timed).

    The vector is `data` from `layout.data_offset` on. Raises `DecodeError` for an offset beyond the data, an
    empty vector, or a NaN or infinite element (naming its index).
    """
    layout = getattr(msg, "layout", None)
    offset = int(getattr(layout, "data_offset", 0) or 0)
    data = np.asarray(msg.data).reshape(-1)
    if offset < 0 or offset > data.size:
        raise DecodeError(f"MultiArray layout.data_offset {offset} is outside its {data.size} data values")
    return ActionSample(stamp_ns=None, names=(), values=_finite_vector(data[offset:], "MultiArray data"))


def decode_joint_state_action(msg: Any) -> ActionSample:
    """Decode sensor_msgs/JointState's `position` (one value per `name`) into a named action vector.

    Raises `DecodeError` when position is empty or not one value per name, or holds NaN or inf (naming the
    joint). Velocity and effort are ignored.
    """
    names = tuple(str(name) for name in msg.name)
    count = np.asarray(msg.position).size
    if names and count != len(names):
        raise DecodeError(f"JointState position has {count} values for {len(names)} joint names "
                          "(the last action needs one per name)")
    values = _finite_vector(msg.position, "JointState position (the last action)", names)
    return ActionSample(stamp_ns=stamp_ns(msg.header), names=names, values=values)


__all__ = ["decode_joint_state_action", "decode_multi_array_action"]
