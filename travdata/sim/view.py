"""Top-down views of a scene: a PNG with grass, pools, obstacles, numbered goals and a trajectory, and a fast
numpy map (`TopDownMap`) with the robot on it, the frames of `PlannerEnv`'s ``rgb_array_topdown`` render mode."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from travdata.errors import ConfigError, CorruptLogError, MissingTopicError
from travdata.sim.scene_spec import GOAL_RADIUS_M, GRASS_RGBA, OBSTACLE_RGBA, POOL_RGBA, SceneSpec


def trajectory_from_log(path: Path, topic: str = "/odom") -> np.ndarray:
    """Base (x, y) positions (N, 2) from the odometry topic of a recorded log (any rosbags-readable format)."""
    # lazy: rosbags' reader (~100 ms) is for this function only; every planner env imports the module (TopDownMap)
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
    # lazy: matplotlib (~0.9 s) and its Agg backend choice only for the PNG; TopDownMap is numpy-only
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
    from matplotlib import patches  # lazy, as in render_topdown (its only caller)

    c, s = np.cos(yaw), np.sin(yaw)
    corner = (x - c * hx + s * hy, y - s * hx - c * hy)
    return patches.Rectangle(corner, 2 * hx, 2 * hy, angle=float(np.degrees(yaw)), color=colour, zorder=z)


ROBOT_RADIUS_M = 0.3
"""Radius of the disk that marks the robot on `TopDownMap` frames (about a Go1's half length)."""
_ROBOT_RGB = (20, 20, 20)
_HEADING_RGB = (250, 250, 250)
_GOAL_RGB = (40, 70, 230)
_ACTIVE_GOAL_RGB = (250, 220, 40)
_TRAIL_RGB = (220, 30, 60)


def _rgb8(rgba: Sequence[float]) -> np.ndarray:
    return np.round(np.asarray(rgba[:3]) * 255.0).astype(np.uint8)


class TopDownMap:
    """A square top-down image of `scene` drawn with numpy (no GL, no matplotlib), x to the right, y up.

    The grass, pools and obstacles are drawn once; `frame` adds the goals (the active one highlighted), the
    path so far and the robot (a dark disk with a light heading bar) on a copy.
    """

    def __init__(self, scene: SceneSpec, size_px: int = 256) -> None:
        if size_px < 16:
            raise ConfigError(f"top-down map size {size_px} px is too small; use at least 16")
        self.scene = scene
        self.size_px = size_px
        half = scene.arena_half_m
        self.m_per_px = 2.0 * half / size_px
        centres = -half + (np.arange(size_px) + 0.5) * self.m_per_px
        xx, yy = np.meshgrid(centres, centres[::-1])  # row 0 is the arena's +y edge
        self._xy = np.stack([xx.ravel(), yy.ravel()], axis=1)
        image = np.empty((size_px * size_px, 3), np.uint8)
        image[:] = _rgb8(GRASS_RGBA)
        for pool in scene.pools:
            image[pool.contains(self._xy)] = _rgb8(POOL_RGBA)
        for obstacle in scene.obstacles:
            image[obstacle.contains(self._xy)] = _rgb8(OBSTACLE_RGBA[obstacle.kind])
        self._background = image.reshape(size_px, size_px, 3)

    def frame(
        self,
        base_xy: np.ndarray,
        yaw: float,
        goals: np.ndarray,
        goal_index: int = 0,
        trail_xy: np.ndarray | None = None,
    ) -> np.ndarray:
        """uint8 (size_px, size_px, 3): the map with `goals` (k, 2) (those before `goal_index` reached, drawn
        thinner), the path `trail_xy` (N, 2) and the robot at `base_xy` (m) heading `yaw` (rad)."""
        out = self._background.copy()
        ring = max(1.5 * self.m_per_px, 0.06)
        for k, goal in enumerate(np.asarray(goals, dtype=float).reshape(-1, 2)):
            width = ring if k >= goal_index else 0.5 * ring
            colour = _ACTIVE_GOAL_RGB if k == goal_index else _GOAL_RGB
            self._paint(out, goal, GOAL_RADIUS_M + width, lambda d, w=width: np.abs(d - GOAL_RADIUS_M) <= w, colour)
        flat = out.reshape(-1, 3)
        if trail_xy is not None and len(trail_xy) > 1:
            flat[self._pixels(self._densify(np.asarray(trail_xy, dtype=float)))] = _TRAIL_RGB
        base = np.asarray(base_xy, dtype=float)
        self._paint(out, base, ROBOT_RADIUS_M, lambda d: d <= ROBOT_RADIUS_M, _ROBOT_RGB)
        heading = np.array([np.cos(yaw), np.sin(yaw)])
        bar = base + np.linspace(0.0, ROBOT_RADIUS_M, 12)[:, None] * heading
        flat[self._pixels(bar)] = _HEADING_RGB
        return out

    def _paint(
        self, image: np.ndarray, centre: np.ndarray, reach_m: float, mask: Callable, colour: Sequence[int]
    ) -> None:
        """Colour the pixels within `reach_m` of `centre` whose distance to it `mask` accepts (in place)."""
        half, n = self.scene.arena_half_m, self.size_px
        c0 = max(int((centre[0] - reach_m + half) / self.m_per_px), 0)
        c1 = min(int((centre[0] + reach_m + half) / self.m_per_px) + 1, n)
        r0 = max(int((half - centre[1] - reach_m) / self.m_per_px), 0)
        r1 = min(int((half - centre[1] + reach_m) / self.m_per_px) + 1, n)
        if c0 >= c1 or r0 >= r1:
            return
        xy = self._xy.reshape(n, n, 2)[r0:r1, c0:c1]
        image[r0:r1, c0:c1][mask(np.hypot(xy[..., 0] - centre[0], xy[..., 1] - centre[1]))] = colour

    def _densify(self, path: np.ndarray) -> np.ndarray:
        """Points along the polyline `path` at most half a pixel apart."""
        seg = np.diff(path, axis=0)
        n = np.maximum(np.ceil(np.hypot(*seg.T) / (0.5 * self.m_per_px)).astype(int), 1)
        steps = [path[i] + np.linspace(0.0, 1.0, n[i], endpoint=False)[:, None] * seg[i] for i in range(len(seg))]
        return np.vstack([*steps, path[-1:]])

    def _pixels(self, xy: np.ndarray) -> np.ndarray:
        """Flat pixel indices of the points `xy` (N, 2) that lie on the map."""
        half = self.scene.arena_half_m
        col = np.floor((xy[:, 0] + half) / self.m_per_px).astype(int)
        row = np.floor((half - xy[:, 1]) / self.m_per_px).astype(int)
        inside = (col >= 0) & (col < self.size_px) & (row >= 0) & (row < self.size_px)
        return row[inside] * self.size_px + col[inside]


__all__ = ["ROBOT_RADIUS_M", "TopDownMap", "render_topdown", "trajectory_from_log"]
