"""Which backend reads a plain ROS2 MCAP faster: rosbags or mcap + mcap-ros2-support, small vs large messages.

Reads every message of each log and deserialises it with both, and prints messages/s and MB/s. travdata's
open_log picks per case from these figures. Usage: .venv/bin/python bench/readers.py [LOG.mcap ...]
(default: builds a 60 s 64x48 log and a 20 s 640x480 log).
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path


def time_rosbags(path: Path, topics: set[str]) -> tuple[int, int, float]:
    from rosbags.highlevel import AnyReader

    from travdata.io.logs.typestores import default_typestore

    t = time.perf_counter()
    n = size = 0
    with AnyReader([path], default_typestore=default_typestore(False)) as reader:
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, _t, raw in reader.messages(connections=conns):
            reader.deserialize(raw, conn.msgtype)
            n += 1
            size += len(raw)
    return n, size, time.perf_counter() - t


def time_mcap(path: Path, topics: set[str]) -> tuple[int, int, float]:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    t = time.perf_counter()
    n = size = 0
    with path.open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        for _schema, _channel, message, _decoded in reader.iter_decoded_messages(topics=list(topics)):
            n += 1
            size += len(message.data)
    return n, size, time.perf_counter() - t


def time_travdata(path: Path, topics: set[str]) -> tuple[int, int, float]:
    from travdata.io.logs.open_log import discover_log, open_log

    t = time.perf_counter()
    n = size = 0
    with open_log(discover_log(path)) as reader:
        for msg in reader.messages(topics):
            msg.decode()
            n += 1
            size += msg.size_bytes
    return n, size, time.perf_counter() - t


def main() -> None:
    from travdata.io.convert.sample_log import SampleLogSpec, write_sample_log

    paths = [Path(p) for p in sys.argv[1:]]
    if not paths:
        work = Path(tempfile.mkdtemp(prefix="travdata-readers-"))
        paths = [write_sample_log(work / "small_64x48.mcap", "mcap", SampleLogSpec(duration_s=60.0)),
                 write_sample_log(work / "large_640x480.mcap", "mcap",
                                  SampleLogSpec(duration_s=20.0, width=640, height=480))]
    groups = {
        "small messages (odom, imu, joints, cmd)": {"/odom", "/imu/data", "/joint_states", "/cmd_vel",
                                                    "/locomotion/state", "/ground_truth"},
        "images": {"/camera/color/image_raw", "/camera/depth/image_rect_raw"},
    }
    for path in paths:
        print(f"{path.name}")
        for label, topics in groups.items():
            for name, func in (("rosbags", time_rosbags), ("mcap-ros2", time_mcap), ("travdata", time_travdata)):
                n, size, secs = func(path, topics)
                print(f"  {label:42s} {name:10s} {n / secs:9.0f} msg/s {size / 1e6 / secs:8.1f} MB/s")


if __name__ == "__main__":
    main()
