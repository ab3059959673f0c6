"""`travdata convert ...`: robot logs into LeRobot datasets."""

from __future__ import annotations

from pathlib import Path

import typer
from rich.console import Console
from rich.table import Table

app = typer.Typer(
    help=(
        "Convert ROS1 .bag, ROS2 rosbag2 (sqlite3 or mcap storage) and plain MCAP logs into LeRobot v3.0 "
        "datasets, resampled to one frame rate.\n\n"
        "Start with `travdata convert inspect LOG` to see what a log holds, then `travdata convert logs LOG... "
        "--out DIR`. Try it without a robot: `travdata convert sample-log sample.mcap`."
    ),
    no_args_is_help=True,
)
console = Console()
if not console.is_terminal:  # piped or captured: do not squeeze tables into 80 columns
    console = Console(width=140)


@app.command("inspect")
def inspect_logs(
    logs: list[Path] = typer.Argument(..., help="Log files or folders (.bag, .mcap, .db3, rosbag2 folder, folder of split bags)."),
) -> None:
    """Print each topic's message type, count, rate, first and last time."""
    from travdata.io.open_log import group_logs, open_log
    from travdata.io.timefmt import format_time_ns

    for log in group_logs(logs):
        with open_log(log) as reader:
            topics = reader.topics(with_times=True)
            table = Table(title=f"{log.name} — {reader.format_name}", title_justify="left")
            for col in ("topic", "type", "count", "rate (Hz)", "first (s)", "last (s)"):
                table.add_column(col, justify="left" if col in ("topic", "type") else "right")
            for info in topics.values():
                rate = f"{info.rate_hz:.1f}" if info.rate_hz else "-"
                table.add_row(info.name, info.msgtype, str(info.count), rate, _secs(info.first_ns),
                              _secs(info.last_ns))
            console.print(table)
            starts = [i.first_ns for i in topics.values() if i.first_ns is not None]
            if starts:
                console.print(f"  starts {format_time_ns(min(starts))}")


@app.command("logs")
def convert_logs_command(
    logs: list[Path] = typer.Argument(..., help="Log files or folders; each is one log (a folder of split bags is one log)."),
    out: Path = typer.Option(..., "--out", "-o", help="Output dataset folder (must not exist unless --overwrite)."),
    preset: str = typer.Option("go1", help="Built-in topic mapping: go1 (Unitree Go1 + RealSense, and travdata's simulator)."),
    mapping: Path | None = typer.Option(None, help="YAML topic mapping overriding the preset (schema: schemas/topic_mapping.schema.json)."),
    fps: float = typer.Option(5.0, help="Output frame rate (the paper's planner runs at 5 Hz)."),
    workers: int = typer.Option(1, help="Logs converted in parallel."),
    executor: str = typer.Option("process", help="process (local pool), ray (a Ray cluster; see --ray-address) or inline."),
    ray_address: str | None = typer.Option(None, help="Ray cluster address (default: start a local Ray instance)."),
    depth_format: str = typer.Option("video", help="video: LeRobot depth video (lossless 12-bit, metres); float32: exact arrays in parquet."),
    depth_max_m: float = typer.Option(8.19, help="Depth video range [0, max] in 4095 steps (2 mm at 8.19 m); 0 marks invalid pixels."),
    time_source: str | None = typer.Option(None, help="header (message stamps) or log (recorder time); default from the mapping (header)."),
    skip_bad: bool = typer.Option(False, help="Convert the good logs and list the bad ones instead of stopping at the first bad log."),
    overwrite: bool = typer.Option(False, help="Replace --out if it exists (only after the new dataset is complete)."),
) -> None:
    """Convert logs into one LeRobot v3.0 dataset (resampled, one or more episodes per log).

    Images take the nearest frame, odometry and IMU interpolate linearly, commands and goals hold their last
    value; frames where a signal is staler than its limit are dropped and end the episode; a silence longer
    than the mapping's gap_s starts a new episode.
    """
    from dataclasses import replace

    from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn
    from travdata.cli.line_progress import make_progress

    from travdata.errors import ConfigError
    from travdata.io.convert_log import ConvertOptions
    from travdata.io.convert_many import convert_logs, quiet_encoders
    from travdata.io.dataset_features import DEPTH_FORMATS, DepthStorage
    from travdata.io.mapping import load_mapping
    from travdata.io.open_log import group_logs

    if depth_format not in DEPTH_FORMATS:
        raise ConfigError(f"--depth-format must be one of {', '.join(DEPTH_FORMATS)}, not {depth_format!r}")
    topic_mapping = load_mapping(preset, mapping)
    if time_source is not None:
        topic_mapping = replace(topic_mapping, time_source=time_source)
    groups = group_logs(logs)
    options = ConvertOptions(fps=fps, depth=DepthStorage(depth_format, depth_max_m))
    quiet_encoders()
    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with make_progress(console, columns) as bar:
        overall = bar.add_task("[bold]all logs", total=len(groups))
        tasks = [bar.add_task(f"  {g.name}", total=None) for g in groups]
        finished: set[int] = set()

        def on_progress(index: int, kind: str, n: int) -> None:
            if kind == "total":
                bar.update(tasks[index], total=n, completed=0)
            elif kind == "advance":
                bar.advance(tasks[index], n)
                task = bar.tasks[tasks[index]]
                if task.total and task.completed >= task.total and index not in finished:
                    finished.add(index)
                    bar.advance(overall)
            elif kind == "done" and index not in finished:
                finished.add(index)
                bar.advance(overall)

        result = convert_logs(groups, out, topic_mapping, options, workers=workers, executor=executor,
                              skip_bad=skip_bad, progress=on_progress, overwrite=overwrite, ray_address=ray_address)
        bar.update(overall, completed=len(groups))
        for task in tasks:
            bar.update(task, completed=bar.tasks[task].total or 0)
    _print_summary(result)


def _secs(t_ns: int | None) -> str:
    return "-" if t_ns is None else f"{t_ns / 1e9:.3f}"


def _print_summary(result) -> None:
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
    console.print(f"[green]wrote {total_frames} frames in {total_eps} episodes to {result.out_dir}[/]")
    for s in result.summaries:
        for topic, n in s.reordered.items():
            console.print(f"[yellow]note:[/] {s.log}: {n} messages on {topic} had stamps running backwards; reordered")
    if result.failed:
        console.print(f"[red]skipped {len(result.failed)} bad log(s):[/]")
        for name, err in result.failed.items():
            console.print(f"  [red]{name}[/]: {err}", soft_wrap=True)


@app.command("sample-log")
def sample_log(
    out: Path = typer.Argument(..., help="Where to write the log (.mcap, .bag, or a folder name for rosbag2)."),
    fmt: str = typer.Option("mcap", "--format", help="mcap, mcap-ros1, rosbag2 (sqlite3), rosbag2-mcap or ros1."),
    seconds: float = typer.Option(10.0, help="Duration of the log."),
    width: int = typer.Option(64, help="Camera width in pixels."),
    height: int = typer.Option(48, help="Camera height in pixels."),
    compressed: bool = typer.Option(False, help="Publish jpeg colour and compressedDepth png instead of raw images."),
) -> None:
    """Write a synthetic Go1-like log whose signals are known functions of time (for trying the converter)."""
    from travdata.io.sample_log import SampleLogSpec, write_sample_log

    spec = SampleLogSpec(duration_s=seconds, width=width, height=height, compressed_images=compressed)
    path = write_sample_log(out, fmt, spec)
    console.print(f"wrote {path} ({fmt}, {seconds:g} s, {width}x{height} RGB-D)")
