"""Top-down PNG of a scene: grass, pools, obstacles, numbered goals and optionally a trajectory."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from travdata.errors import CorruptLogError, MissingTopicError
from travdata.sim.scene import GOAL_RADIUS_M, GRASS_RGBA, OBSTACLE_RGBA, POOL_RGBA, SceneSpec


def trajectory_from_log(path: Path, topic: str = "/odom") -> np.ndarray:
    """Base (x, y) positions (N, 2) from the odometry topic of a recorded log (any rosbags-readable format)."""
    from rosbags.highlevel import AnyReader, AnyReaderError

    path = Path(path)
    try:
        with AnyReader([path]) as reader:
            conns = [c for c in reader.connections if c.topic == topic]
            if not conns:
                raise MissingTopicError(f"{path}: no {topic} topic; record with `travdata sim record` or pick --topic")
            xy = []
            for conn, _t, raw in reader.messages(connections=conns):
                p = reader.deserialize(raw, conn.msgtype).pose.pose.position
                xy.append((p.x, p.y))
    except AnyReaderError as exc:
        raise CorruptLogError(f"{path}: cannot read the log ({exc}); is it a complete recording?") from exc
    return np.asarray(xy, dtype=float).reshape(-1, 2)


def render_topdown(
    scene: SceneSpec,
    out: Path,
    trajectory_xy: np.ndarray | None = None,
    *,
    size_px: int = 900,
    title: str | None = None,
) -> Path:
    """Write a top-down PNG of `scene` (and `trajectory_xy` (N, 2) if given) to `out`; returns `out`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import patches

    half = scene.arena_half_m
    dpi = 100
    fig, ax = plt.subplots(figsize=(size_px / dpi, size_px / dpi), dpi=dpi)
    ax.add_patch(patches.Rectangle((-half, -half), 2 * half, 2 * half, color=GRASS_RGBA[:3], zorder=0))
    for pool in scene.pools:
        if pool.shape == "disk":
            ax.add_patch(patches.Circle((pool.x, pool.y), pool.size[0], color=POOL_RGBA[:3], zorder=1))
        else:
            ax.add_patch(_rect(pool.x, pool.y, pool.size[0], pool.size[1], pool.yaw, POOL_RGBA[:3], 1))
        ax.text(pool.x, pool.y, f"μ={pool.friction:.2f}", ha="center", va="center", fontsize=6, zorder=2)
    for obs in scene.obstacles:
        shape, size = obs.footprint
        colour = OBSTACLE_RGBA[obs.kind][:3]
        if shape == "disk":
            ax.add_patch(patches.Circle((obs.x, obs.y), size[0], color=colour, zorder=3))
        else:
            ax.add_patch(_rect(obs.x, obs.y, size[0], size[1], obs.yaw, colour, 3))
    for k, (gx, gy) in enumerate(scene.goals):
        ax.add_patch(patches.Circle((gx, gy), GOAL_RADIUS_M, fill=False, ls="--", lw=1.5, ec="blue", zorder=4))
        ax.text(gx, gy, str(k + 1), ha="center", va="center", color="blue", fontsize=9, zorder=4)
    sx, sy, syaw = scene.start
    ax.arrow(sx, sy, 0.8 * np.cos(syaw), 0.8 * np.sin(syaw), width=0.08, color="black", zorder=5)
    if trajectory_xy is not None and len(trajectory_xy):
        t = np.asarray(trajectory_xy, dtype=float)
        ax.plot(t[:, 0], t[:, 1], color="crimson", lw=1.5, zorder=6)
    ax.set_xlim(-half, half)
    ax.set_ylim(-half, half)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title or f"scene {scene.name} (seed {scene.seed}, goals {scene.goal_seed})")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out


def _rect(x: float, y: float, hx: float, hy: float, yaw: float, colour: Sequence[float], z: int) -> object:
    from matplotlib import patches

    c, s = np.cos(yaw), np.sin(yaw)
    corner = (x - c * hx + s * hy, y - s * hx - c * hy)
    return patches.Rectangle(corner, 2 * hx, 2 * hy, angle=float(np.degrees(yaw)), color=colour, zorder=z)


__all__ = ["render_topdown", "trajectory_from_log"]
