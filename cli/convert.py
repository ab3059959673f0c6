"""`travdata convert ...`: robot logs into LeRobot datasets."""

from __future__ import annotations

import json
import math
from dataclasses import asdict, replace
from enum import StrEnum
from pathlib import Path

import typer
from rich import box
from rich.console import Console
from rich.table import Table
from rich.text import Text
from travdata.cli.line_progress import make_progress
from travdata.cli.output import JSON_HELP, print_json, progress_console

from travdata.errors import ConfigError
from travdata.io.output_dir import check_output_dir, check_output_log
from travdata.io.timefmt import format_time_ns

app = typer.Typer(
    help=(
        "Convert ROS1 .bag, ROS2 rosbag2 (sqlite3 or mcap storage) and plain MCAP logs into LeRobot v3.0 "
        "datasets, resampled to one frame rate.\n\n"
        "Start with `travdata convert inspect LOG` to see what a log holds, then `travdata convert logs LOG... "
        "--out DIR`. Try it without a robot: `travdata convert sample-log sample.mcap`."
    ),
    no_args_is_help=True,
)
# markup and emoji off: log, topic and file names are the user's and are printed as they are (`run[red].mcap`).
console = Console(markup=False, emoji=False, highlight=False)
if not console.is_terminal:  # piped or captured: do not squeeze tables into 80 columns
    console = Console(width=140, markup=False, emoji=False, highlight=False)


# Option choices, so --help and shell completion list them and a wrong value is refused before any work. The
# values are the library's (mapping.PRESETS, mapping.TIME_SOURCES, convert_many.EXECUTORS,
# dataset_features.DEPTH_FORMATS, log_writer.LOG_FORMATS), written out here so `travdata --help` does not import
# numpy and the converter; tests/cli/test_cli_convert.py checks that they stay equal.
class Preset(StrEnum):
    """Built-in topic mappings."""

    GO1 = "go1"


class Executor(StrEnum):
    """Where logs (and benchmark runs) are processed."""

    PROCESS = "process"
    RAY = "ray"
    INLINE = "inline"


class DepthFormat(StrEnum):
    """How depth is stored in the dataset."""

    VIDEO = "video"
    FLOAT32 = "float32"


class TimeSource(StrEnum):
    """Which clock places messages on the frame grid."""

    HEADER = "header"
    LOG = "log"


class LogFormat(StrEnum):
    """Formats `sample-log` writes."""

    MCAP = "mcap"
    MCAP_ROS1 = "mcap-ros1"
    ROSBAG2 = "rosbag2"
    ROSBAG2_MCAP = "rosbag2-mcap"
    ROS1 = "ros1"


FOLDER_FORMATS = (LogFormat.ROSBAG2, LogFormat.ROSBAG2_MCAP)
"""sample-log formats written as a folder (rosbag2: metadata.yaml beside the storage file)."""


@app.command("inspect")
def inspect_logs(
    logs: list[Path] = typer.Argument(..., help="Log files or folders (.bag, .mcap, .db3, rosbag2 folder, folder of split bags)."),
    as_json: bool = typer.Option(False, "--json", help="Print one JSON object per log (a JSON list) instead of tables."),
) -> None:
    """Print each topic's message type, count, rate, size, serialisation, image encoding and size, first and last
    time, and each CameraInfo topic's calibration (size, distortion model, fx fy cx cy, frame).

    Topics travdata cannot decode (protobuf or json channels, a missing or empty message definition) are marked;
    `convert logs` skips them unless the mapping names them. A camera's CameraInfo topic is what a mapping's
    `info` names: its intrinsics are then stored in the dataset beside the camera's feature.
    """
    # lazy: the log readers (rosbags, ~0.1 s) load only when this command runs, so `travdata --help` stays fast
    from travdata.io.logs.log_inventory import inventory
    from travdata.io.logs.open_log import group_logs

    inventories = [inventory(log) for log in group_logs(logs)]
    if as_json:
        typer.echo(json.dumps([inv.to_json() for inv in inventories], indent=2))
        return
    for inv in inventories:
        # plain text (console has markup off); light borders so a wide topic table still fits 140 columns
        table = Table(title=f"{inv.log} — {inv.format_name}", title_justify="left", box=box.SIMPLE_HEAD)
        starts = [t.first_ns for t in inv.topics if t.first_ns is not None]
        start_ns = min(starts) if starts else None
        columns = ("topic", "type", "count", "Hz", "MB", "wire", "image", "first (+s)", "last (+s)")
        for col in columns:
            # topic and type never wrap or truncate (grep-able); the other columns give way
            keep_whole = col in ("topic", "type")
            numeric = col in ("count", "Hz", "MB", "first (+s)", "last (+s)")
            table.add_column(col, justify="right" if numeric else "left", no_wrap=keep_whole,
                             overflow="ignore" if keep_whole else "fold")
        for t in inv.topics:
            table.add_row(
                t.topic, t.msgtype, str(t.count), f"{t.rate_hz:.1f}" if t.rate_hz else "-",
                "-" if t.total_bytes is None else f"{t.total_bytes / 1e6:.2f}", t.serialization or "-",
                _image_column(t.image_encoding, t.image_size), _since(t.first_ns, start_ns),
                _since(t.last_ns, start_ns),
            )
        console.print(table)
        if start_ns is not None:
            console.print(f"  starts {format_time_ns(start_ns)} (first/last count from here; wire: how the log "
                          "serialises the topic; image: pixel encoding or compression of the first message)")
        for t in inv.topics:
            if t.calibration is not None:
                c = t.calibration
                console.print(f"  camera calibration {t.topic}: {c.width}x{c.height} {c.distortion_model}, fx {c.fx:.2f} "
                              f"fy {c.fy:.2f} cx {c.cx:.2f} cy {c.cy:.2f}, frame {c.frame_id or '-'}")
        for t in inv.topics:
            if t.unreadable:
                console.print(f"  not decodable, skipped unless mapped: {t.topic} ({t.unreadable})")


def _image_column(encoding: str | None, size: tuple[int, int] | None) -> str:
    """The image column: encoding or compression, and the size when the log's raw images carry it."""
    if encoding is None:
        return "-"
    return encoding if size is None else f"{encoding} {size[0]}x{size[1]}"


@app.command("logs")
def convert_logs_command(
    logs: list[Path] = typer.Argument(..., help="Log files or folders; each is one log (a folder of split bags is one log)."),
    out: Path = typer.Option(..., "--out", "-o", help="Output dataset folder (must not exist unless --overwrite)."),
    preset: Preset = typer.Option(Preset.GO1, help="Built-in topic mapping: go1 (Unitree Go1 + RealSense, and travdata's simulator)."),
    mapping: Path | None = typer.Option(None, help="YAML topic mapping overriding the preset (schema: schemas/topic_mapping.schema.json)."),
    fps: float = typer.Option(5.0, help="Output frame rate (the paper's planner runs at 5 Hz)."),
    workers: int = typer.Option(1, min=1, help="Logs converted in parallel."),
    executor: Executor = typer.Option(Executor.PROCESS, help="process (local pool), ray (a Ray cluster; see --ray-address) or inline."),
    ray_address: str | None = typer.Option(None, help="Ray cluster address (default: start a local Ray instance)."),
    depth_format: DepthFormat = typer.Option(DepthFormat.VIDEO, help="video: LeRobot depth video (lossless 12-bit over [0, --depth-max-m] m); float32: exact metres as LeRobot depth images (one raw float32 TIFF per frame, loaded as (1, H, W)); long float32 runs are written as consecutive episodes of about 32 MiB each, marked in meta/travdata.json (episode_continues)."),
    depth_max_m: float = typer.Option(8.19, help="Depth video range [0, max] in 4095 steps (2 mm at 8.19 m); 0 marks invalid pixels."),
    time_source: TimeSource | None = typer.Option(None, help="header (message stamps) or log (recorder time); default from the mapping (header)."),
    skip_bad: bool = typer.Option(False, help="Convert the good logs and list the bad ones instead of stopping at the first bad log."),
    overwrite: bool = typer.Option(False, help="Replace --out if it exists (only after the new dataset is complete)."),
    as_json: bool = typer.Option(False, "--json", help=JSON_HELP),
) -> None:
    """Convert logs into one LeRobot v3.0 dataset (resampled, one or more episodes per log).

    Images take the nearest frame, odometry and IMU interpolate linearly, commands and goals hold their last
    value; frames where a signal is staler than its limit are dropped and end the episode; a silence longer
    than the mapping's gap_s starts a new episode.
    """
    result = convert_to_dataset(
        logs, out, preset=preset, mapping=mapping, fps=fps, workers=workers, executor=executor,
        ray_address=ray_address, depth_format=depth_format, depth_max_m=depth_max_m, time_source=time_source,
        skip_bad=skip_bad, overwrite=overwrite, progress_to=progress_console(as_json),
    )
    if as_json:
        print_json(conversion_json(result))
    else:
        print_summary(result)


def convert_to_dataset(
    logs: list[Path], out: Path, *, preset: str = Preset.GO1, mapping: Path | None = None, fps: float = 5.0,
    workers: int = 1, executor: str = Executor.PROCESS, ray_address: str | None = None,
    depth_format: str = DepthFormat.VIDEO, depth_max_m: float = 8.19, time_source: str | None = None,
    skip_bad: bool = False, overwrite: bool = False, progress_to: Console | None = None,
):
    """`convert logs` without its summary: check every option, convert with progress on `progress_to` (default
    stdout), return the library's ConversionResult (quickstart calls it too)."""
    # lazy: numpy, the readers and the converter (~0.4 s) and rich's progress bars load only when converting
    from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn

    from travdata.io.convert.convert_log import ConvertOptions
    from travdata.io.convert.convert_many import LogProgress, convert_logs, quiet_encoders
    from travdata.io.convert.dataset_features import DepthStorage
    from travdata.io.convert.mapping import load_mapping
    from travdata.io.logs.open_log import group_logs

    # Every option and the mapping are checked before a log is opened; a refused value names its option.
    try:
        depth = DepthStorage(DepthFormat(depth_format).value, depth_max_m)
    except ConfigError as exc:
        raise ConfigError(f"--depth-max-m {depth_max_m:g}: {exc}") from None
    try:
        options = ConvertOptions(fps=fps, depth=depth)
    except ConfigError as exc:
        raise ConfigError(f"--fps {fps:g}: {exc}") from None
    topic_mapping = load_mapping(Preset(preset).value, mapping)
    if time_source is not None:
        topic_mapping = replace(topic_mapping, time_source=TimeSource(time_source).value)
    groups = group_logs(logs)
    # convert_logs checks --out too, once its progress has begun; checked here first, a refusal is the only line
    check_output_dir(out, [f for g in groups for f in g.files], overwrite)
    quiet_encoders()
    columns = (TextColumn("{task.description}", markup=False), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with make_progress(progress_to or progress_console(False), columns) as bar:
        overall = bar.add_task("all logs", total=len(groups))
        tasks = [bar.add_task(f"  {g.name}", total=None) for g in groups]
        finished: set[int] = set()

        def on_progress(update: LogProgress) -> None:
            index, kind = update.log_index, update.kind
            if kind == "total":
                bar.update(tasks[index], total=update.count, completed=0)
            elif kind == "advance":
                bar.advance(tasks[index], update.count)
                task = bar.tasks[tasks[index]]
                if task.total and task.completed >= task.total and index not in finished:
                    finished.add(index)
                    bar.advance(overall)
            elif kind == "done" and index not in finished:
                finished.add(index)
                bar.advance(overall)

        result = convert_logs(groups, out, topic_mapping, options, workers=workers, executor=Executor(executor).value,
                              skip_bad=skip_bad, progress=on_progress, overwrite=overwrite, ray_address=ray_address)
        bar.update(overall, completed=len(groups))
        for task in tasks:
            bar.update(task, completed=bar.tasks[task].total or 0)
    return result


def conversion_json(result) -> dict:
    """The summary `convert logs --json` prints: totals, each log's summary (as meta/travdata.json records it),
    the failed logs and the notes the text summary prints."""
    return {
        "out": str(result.out_dir),
        "seconds": result.seconds,
        "frames": sum(s.frames for s in result.summaries),
        "episodes": sum(s.episodes for s in result.summaries),
        "logs": [asdict(s) for s in result.summaries],
        "failed": dict(result.failed),
        "notes": [{"kind": kind, "text": text} for kind, text in summary_notes(result.summaries, result.failed)],
    }


def _since(t_ns: int | None, start_ns: int | None) -> str:
    return "-" if t_ns is None or start_ns is None else f"{(t_ns - start_ns) / 1e9:.3f}"


def print_summary(result) -> None:
    """Tables of what each log gave, then one plain line per thing the user should know (names as given)."""
    table = Table(title=f"Dataset {result.out_dir} ({result.seconds:.1f} s)", title_justify="left")
    for col in ("log", "format", "messages", "grid frames", "frames", "episodes", "dropped frames (why)"):
        table.add_column(col, justify="right" if col not in ("log", "format", "dropped frames (why)") else "left")
    for s in result.summaries:
        dropped = ", ".join(f"{n} {why}" for why, n in s.dropped.items()) or "0"
        table.add_row(s.log, s.format_name, str(s.messages), str(s.grid_frames), str(s.frames), str(s.episodes),
                      dropped)
    console.print(table)
    roles = list(dict.fromkeys(r for s in result.summaries for r in s.worst_staleness_s))
    stale = Table(title="Worst staleness in kept frames (ms)", title_justify="left")
    stale.add_column("log")
    for role in roles:
        stale.add_column(role, justify="right")
    for s in result.summaries:
        stale.add_row(s.log, *(f"{s.worst_staleness_s[r] * 1000:.0f}" if r in s.worst_staleness_s else "-"
                               for r in roles))
    console.print(stale)
    total_frames = sum(s.frames for s in result.summaries)
    total_eps = sum(s.episodes for s in result.summaries)
    console.print(Text(f"wrote {total_frames} frames in {total_eps} episodes to {result.out_dir}", style="green"))
    for kind, text in summary_notes(result.summaries, result.failed):
        console.print(Text.assemble((f"{kind}:", _NOTE_STYLE[kind]), f" {text}"), soft_wrap=True)


_NOTE_STYLE = {"clock": "cyan", "depth": "yellow", "note": "yellow", "skipped topic": "yellow", "failed": "red"}


def summary_notes(summaries, failed: dict[str, str]) -> list[tuple[str, str]]:
    """(kind, plain text) lines after the tables: per log its clocks, depth clipping, clock notes, topics it
    skipped and messages it reordered; then every log that failed (keyed by its path, printed as given)."""
    notes: list[tuple[str, str]] = []
    for s in summaries:
        clocks: dict[str, list[str]] = {}
        for role, clock in s.clock_by_role.items():
            clocks.setdefault(clock, []).append(role)
        if clocks:
            notes.append(("clock", f"{s.log}: " + "; ".join(f"{c} for {', '.join(r)}" for c, r in clocks.items())))
        pixels = s.depth_out_of_range_pixels
        if pixels:
            seen = s.depth_max_seen_m
            deepest = f" (deepest {seen:.2f} m)" if seen is not None else ""
            suggested = s.suggested_depth_max_m
            fix = f"pass --depth-max-m {suggested:g}" if suggested is not None else "raise --depth-max-m"
            notes.append(("depth", f"{s.log}: {pixels} depth pixels in {s.depth_out_of_range_frames} of {s.frames} "
                                   f"frames lay beyond the depth video's range and were clipped{deepest}; {fix} "
                                   f"(or --depth-format float32) to keep them"))
        parts = sum(s.episode_continues)
        if parts:
            notes.append(("note", f"{s.log}: {parts} episode(s) continue the one before (a long float32-depth run "
                                  "split to bound memory; episode_continues in meta/travdata.json)"))
        notes.extend(("note", f"{s.log}: {note}") for note in s.clock_notes)
        notes.extend(("skipped topic", f"{s.log}: {topic} is not mapped and cannot be decoded ({why})")
                     for topic, why in s.skipped_topics.items())
        notes.extend(("note", f"{s.log}: {n} messages on {topic} had stamps running backwards; reordered")
                     for topic, n in s.reordered.items())
    notes.extend(("failed", f"{path}: {err}") for path, err in failed.items())
    return notes


@app.command("sample-log")
def sample_log(
    out_arg: Path | None = typer.Argument(None, metavar="[OUT]", help="Where to write the log (.mcap, .bag, or a folder name for rosbag2); or give --out."),
    out_opt: Path | None = typer.Option(None, "--out", "-o", help="Where to write the log, as the OUT argument does (give one of them)."),
    fmt: LogFormat = typer.Option(LogFormat.MCAP, "--format", help="mcap, mcap-ros1, rosbag2 (sqlite3), rosbag2-mcap or ros1."),
    seconds: float = typer.Option(10.0, help="Duration of the log (> 0)."),
    width: int = typer.Option(64, min=1, help="Camera width in pixels."),
    height: int = typer.Option(48, min=1, help="Camera height in pixels."),
    compressed: bool = typer.Option(False, help="Publish jpeg colour and compressedDepth png instead of raw images."),
    overwrite: bool = typer.Option(False, help="Replace OUT if it exists (a file, or a rosbag2 folder for rosbag2 formats)."),
) -> None:
    """Write a synthetic Go1-like log whose signals are known functions of time (for trying the converter)."""
    # lazy: numpy and the log writers (~0.3 s) load only when this command runs, so `travdata --help` stays fast
    from travdata.io.convert.sample_log import SampleLogSpec, write_sample_log

    if (out_arg is None) == (out_opt is None):
        given = "both OUT and --out" if out_arg is not None else "neither OUT nor --out"
        raise ConfigError(f"sample-log writes one log: give OUT or --out/-o, not {given}")
    out = out_arg if out_arg is not None else out_opt
    what = "OUT" if out_arg is not None else "--out"
    fmt = LogFormat(fmt)
    if not (math.isfinite(seconds) and seconds > 0):  # the spec refuses it too, naming its field, not the option
        raise ConfigError(f"--seconds must be a finite number of seconds > 0, not {seconds:g}")
    spec = SampleLogSpec(duration_s=seconds, width=width, height=height, compressed_images=compressed)
    check_output_log(out, [], overwrite, folder=fmt in FOLDER_FORMATS, what=what)
    path = write_sample_log(out, fmt.value, spec)
    console.print(f"wrote {path} ({fmt.value}, {seconds:g} s, {width}x{height} RGB-D)")
