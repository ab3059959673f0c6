"""Peak memory of `convert logs` against log length, gap length and depth format.

Each conversion runs in a fresh child process (inline executor, so the conversion is that process); its peak
resident set size is the kernel's ru_maxrss for that child (os.wait4), so nothing is sampled and nothing
is missed ("peak MiB", what `/usr/bin/time -v` reports for `travdata convert logs`). The child also reports
its own ru_maxrss just before the interpreter tears down ("work MiB"): tearing down torch's and LeRobot's
modules alone adds about 150 MiB at exit. Logs are travdata's sample log; a gap moves every message from the
middle of the log on by the gap length (header stamps and log times alike), as split recordings days apart or
one bad clock jump would.

    .venv/bin/python bench/convert_memory.py                      # 15/30/60 s, gaps none/1e6 s/week, 640x480
    .venv/bin/python bench/convert_memory.py --lengths 4 --gap-length 4 --width 64 --height 48   # a smoke run

Prints one table: log length, gap, depth format, frames, episodes, wall time, work and peak RSS. Its first row is
the floor: a child that only imports what a conversion imports (LeRobot's writer pulls in torch, datasets,
pyarrow and PyAV), before it reads a log or encodes a frame.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

NS = 1_000_000_000
WEEK_S = 7 * 24 * 3600.0
GAPS = {"none": 0.0, "1e6 s": 1e6, "week": WEEK_S}


def _shift_header(message: object, shift_ns: int) -> object:
    stamp = message.header.stamp
    total = stamp.sec * NS + stamp.nanosec + shift_ns
    new_stamp = type(stamp)(sec=total // NS, nanosec=total % NS)
    return dataclasses.replace(message, header=dataclasses.replace(message.header, stamp=new_stamp))


def write_log(path: Path, seconds: float, gap_s: float, width: int, height: int) -> Path:
    """The sample log (mcap) with every message from seconds/2 on moved gap_s later."""
    from mcap.reader import make_reader
    from mcap.writer import CompressionType
    from mcap.writer import Writer as McapWriter

    from travdata.io.convert.sample_log import T0_NS, SampleLogSpec, write_sample_log

    spec = SampleLogSpec(duration_s=seconds, width=width, height=height)
    if not gap_s:
        return write_sample_log(path, "mcap", spec)
    split_ns = T0_NS + int(seconds / 2 * NS)
    shift_ns = int(gap_s * NS)

    def later(topic: str, log_time_ns: int, message: object) -> object:
        late = log_time_ns >= split_ns and hasattr(message, "header")
        return _shift_header(message, shift_ns) if late else message

    src = write_sample_log(path.with_name(f"{path.stem}-src.mcap"), "mcap", spec, edit=later)
    with src.open("rb") as stream, path.open("wb") as out:
        reader = make_reader(stream)
        writer = McapWriter(out, compression=CompressionType.ZSTD)
        writer.start(profile=reader.get_header().profile, library="travdata bench")
        schemas: dict[int, int] = {}
        channels: dict[int, int] = {}
        for schema, channel, message in reader.iter_messages(log_time_order=True):
            if schema.id not in schemas:
                schemas[schema.id] = writer.register_schema(schema.name, schema.encoding, schema.data)
            if channel.id not in channels:
                channels[channel.id] = writer.register_channel(channel.topic, channel.message_encoding,
                                                               schemas[schema.id], channel.metadata)
            t = message.log_time + (shift_ns if message.log_time >= split_ns else 0)
            writer.add_message(channels[channel.id], t, message.data, t)
        writer.finish()
    src.unlink()
    return path


def convert_child(log: Path, out: Path, depth_format: str, depth_max_m: float, fps: float) -> None:
    """Child-process entry: convert one log inline and print its summary as one JSON line."""
    if depth_format == "imports":
        from lerobot.datasets.lerobot_dataset import LeRobotDataset  # noqa: F401  (the floor: imports only)

        import travdata.io.convert.convert_many  # noqa: F401

        _report({})
        return
    from travdata.io.convert.convert_log import ConvertOptions
    from travdata.io.convert.convert_many import convert_logs
    from travdata.io.convert.dataset_features import DepthStorage
    from travdata.io.convert.mapping import load_mapping
    from travdata.io.logs.open_log import group_logs

    options = ConvertOptions(fps=fps, depth=DepthStorage(depth_format, depth_max_m))
    result = convert_logs(group_logs([log]), out, load_mapping(), options, executor="inline")
    (s,) = result.summaries
    _report({"frames": s.frames, "episodes": s.episodes, "grid_frames": s.grid_frames})


def _report(summary: dict) -> None:
    """Print the summary with this process's peak RSS so far, as one JSON line."""
    summary["work_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(json.dumps(summary), flush=True)


def measure(log: Path, out: Path, depth_format: str, depth_max_m: float, fps: float) -> dict:
    """Run one conversion in a child process; its summary, wall time and peak RSS (MiB)."""
    cmd = [sys.executable, __file__, "--child", str(log), str(out), depth_format, str(depth_max_m), str(fps)]
    started = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    _pid, status, usage = os.wait4(proc.pid, 0)
    proc.returncode = os.waitstatus_to_exitcode(status)
    stdout, stderr = proc.stdout.read(), proc.stderr.read()
    seconds = time.perf_counter() - started
    if proc.returncode != 0:
        tail = stderr.strip().splitlines()[-1:] or ["(no output)"]
        return {"error": f"exit {proc.returncode}: {tail[0]}", "seconds": seconds, "peak_mib": usage.ru_maxrss / 1024}
    summary = json.loads(stdout.strip().splitlines()[-1])
    return {**summary, "seconds": seconds, "peak_mib": usage.ru_maxrss / 1024}


def main() -> None:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        log, out, fmt, max_m, fps = sys.argv[2:7]
        convert_child(Path(log), Path(out), fmt, float(max_m), float(fps))
        return
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--lengths", type=float, nargs="+", default=[15.0, 30.0, 60.0], help="log lengths, s")
    parser.add_argument("--gap-length", type=float, default=15.0, help="log length for the gap rows, s")
    parser.add_argument("--gaps", nargs="*", default=["1e6 s", "week"], choices=[g for g in GAPS if g != "none"])
    parser.add_argument("--formats", nargs="+", default=["video", "float32"], choices=["video", "float32"])
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--fps", type=float, default=5.0)
    parser.add_argument("--depth-max-m", type=float, default=8.19)
    parser.add_argument("--work", type=Path, default=None, help="folder for logs and outputs (default: a temp dir)")
    args = parser.parse_args()
    work = args.work or Path(tempfile.mkdtemp(prefix="travdata-mem-"))
    work.mkdir(parents=True, exist_ok=True)
    cases = [(length, "none") for length in args.lengths] + [(args.gap_length, gap) for gap in args.gaps]
    print(f"{args.width}x{args.height} RGB-D at {args.fps:g} fps; peak RSS of each conversion's own process")
    print(f"{'log s':>6} {'gap':>6} {'depth':>8} {'frames':>7} {'episodes':>8} {'wall s':>7} {'work MiB':>9} "
          f"{'peak MiB':>9}")
    try:
        r = measure(work / "none.mcap", work / "none", "imports", args.depth_max_m, args.fps)
        print(f"{'-':>6} {'-':>6} {'imports':>8} {'-':>7} {'-':>8} {r['seconds']:>7.1f} {r['work_mib']:>9.0f} "
              f"{r['peak_mib']:>9.0f}", flush=True)
        for length, gap in cases:
            log = write_log(work / f"log-{length:g}-{gap.replace(' ', '')}.mcap", length, GAPS[gap], args.width,
                            args.height)
            for fmt in args.formats:
                out = work / f"out-{log.stem}-{fmt}"
                r = measure(log, out, fmt, args.depth_max_m, args.fps)
                shutil.rmtree(out, ignore_errors=True)
                counts = f"{r.get('frames', '-'):>7} {r.get('episodes', '-'):>8}"
                work_mib = f"{r['work_mib']:>9.0f}" if "work_mib" in r else f"{'-':>9}"
                line = f"{length:>6g} {gap:>6} {fmt:>8} {counts} {r['seconds']:>7.1f} {work_mib} {r['peak_mib']:>9.0f}"
                print(line + (f"  {r['error']}" if "error" in r else ""), flush=True)
            log.unlink()
    finally:
        if args.work is None:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
