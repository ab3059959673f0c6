"""Conversion overhead: full `convert logs` time against raw read + deserialise and encoding alone.

Builds a 640x480 RGB-D sample log, then times in one run:
  read    rosbags: every message read and deserialised (the floor for touching the log),
  encode  LeRobot's writer on the same kept frames, already decoded in memory (the floor for writing),
  full    travdata's conversion of the log (both passes, decoding, resampling, writing, merge),
and prints full / (read + encode); the target is at most 1.25.

Usage: .venv/bin/python bench/convert.py [--seconds 120] [--fps 5] [--format mcap]
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seconds", type=float, default=120.0)
    parser.add_argument("--fps", type=float, default=5.0)
    parser.add_argument("--format", default="mcap")
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--keep", type=Path, default=None, help="Folder to keep the log in (default: a temp dir).")
    args = parser.parse_args()

    from lerobot.datasets.lerobot_dataset import LeRobotDataset
    from rosbags.highlevel import AnyReader

    from travdata.io.convert.convert_log import ConvertOptions
    from travdata.io.convert.convert_many import convert_logs, quiet_encoders
    from travdata.io.convert.dataset_features import DepthStorage
    from travdata.io.convert.mapping import load_mapping
    from travdata.io.convert.sample_log import SampleLogSpec, color_image, depth_image_mm, write_sample_log
    from travdata.io.dataset.writer import create_lossless_writer, depth_encoder_config
    from travdata.io.logs.open_log import group_logs
    from travdata.io.logs.typestores import default_typestore

    quiet_encoders()
    work = args.keep or Path(tempfile.mkdtemp(prefix="travdata-bench-"))
    work.mkdir(parents=True, exist_ok=True)
    suffix = {"mcap": ".mcap", "ros1": ".bag", "rosbag2": "", "rosbag2-mcap": "", "mcap-ros1": ".mcap"}[args.format]
    log = work / f"bench_{args.width}x{args.height}_{args.seconds:g}s{suffix}"
    spec = SampleLogSpec(duration_s=args.seconds, width=args.width, height=args.height)
    if not log.exists():
        t = time.perf_counter()
        write_sample_log(log, args.format, spec)
        print(f"built {log} in {time.perf_counter() - t:.1f} s")
    size_mb = sum(p.stat().st_size for p in ([log] if log.is_file() else log.rglob("*"))) / 1e6
    print(f"log: {args.format}, {args.seconds:g} s, {args.width}x{args.height} RGB-D at 15 Hz, {size_mb:.0f} MB")

    t = time.perf_counter()
    n_msgs = 0
    with AnyReader([log], default_typestore=default_typestore(args.format in ("ros1", "mcap-ros1"))) as reader:
        for conn, _t, raw in reader.messages():
            reader.deserialize(raw, conn.msgtype)
            n_msgs += 1
    read_s = time.perf_counter() - t
    print(f"read    {read_s:7.1f} s  ({n_msgs} messages read and deserialised with rosbags)")

    out = work / "full"
    shutil.rmtree(out, ignore_errors=True)
    depth = DepthStorage()
    t = time.perf_counter()
    result = convert_logs(group_logs([log]), out, load_mapping(), ConvertOptions(fps=args.fps, depth=depth),
                          executor="inline")
    full_s = time.perf_counter() - t
    frames = result.summaries[0].frames
    print(f"full    {full_s:7.1f} s  ({frames} frames at {args.fps:g} fps)")

    times_s = (np.array(result.summaries[0].episode_start_ns[0]) - 1_700_000_000_000_000_000) / 1e9 \
        + np.arange(frames) / args.fps
    ks = np.round(times_s * spec.camera_hz).astype(int)
    rgb = [color_image(int(k), args.height, args.width) for k in ks]
    dep = [(depth_image_mm(int(k), args.height, args.width) / 1000.0).astype(np.float32)[..., None] for k in ks]
    feats = {
        "observation.images.rgb": {"dtype": "video", "shape": (args.height, args.width, 3),
                                   "names": ["height", "width", "channels"]},
        "observation.images.depth": {"dtype": "video", "shape": (args.height, args.width, 1),
                                     "names": ["height", "width", "channels"], "info": {"is_depth_map": True}},
    }
    enc_root = work / "encode_only"
    shutil.rmtree(enc_root, ignore_errors=True)
    t = time.perf_counter()
    ds = create_lossless_writer(LeRobotDataset, "local/encode_only", fps=round(args.fps), features=feats,
                                root=enc_root, depth_encoder=depth_encoder_config(depth.max_m))
    for i in range(frames):
        ds.add_frame({"observation.images.rgb": rgb[i], "observation.images.depth": dep[i], "task": "t"})
    ds.save_episode()
    ds.finalize()
    encode_s = time.perf_counter() - t
    print(f"encode  {encode_s:7.1f} s  (LeRobot writer, same {frames} frames already in memory)")
    ratio = full_s / (read_s + encode_s)
    print(f"ratio full / (read + encode) = {ratio:.2f}  (target <= 1.25)")
    if args.keep is None:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
