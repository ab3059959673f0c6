"""The scene spec: grass, low-friction pools, obstacles, start and goals as one frozen, JSON-ready record.

A `SceneSpec` holds plain numbers (`to_dict` / `from_dict`, checked against `schemas/scene.schema.json`); the
constants here are what every consumer of a spec shares: pool friction and contact priority, goal radius,
colours. `travdata.sim.scene` generates specs from presets, `travdata.sim.routes` checks their routes,
`travdata.sim.scene_mjcf` turns them into MJCF; nothing here imports MuJoCo.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from travdata.errors import ConfigError
from travdata.schemas import validate

OBSTACLE_KINDS = ("cone", "tree", "box", "wall", "human")
"""cone, tree (cylinder trunk) and box appear in every scene; wall and human only in the unseen scene."""

POOL_SHAPES = ("rect", "disk")

GOAL_RADIUS_M = 0.5
"""A goal counts as reached when the base is within this horizontal distance of it."""

GRASS_FRICTION = 1.0
GRASS_RGBA = (0.26, 0.55, 0.20, 1.0)
POOL_RGBA = (0.58, 0.58, 0.60, 1.0)
POOL_FRICTION_RANGE = (0.05, 0.1)
"""Sliding friction of pools: ice-like, low enough that the trot slips and shakes (grass has 1.0)."""
POOL_TOP_M = 0.015
"""Pools are thin slabs whose top sits this far above the grass, so feet on a pool touch only the pool."""
POOL_PRIORITY = 2
"""Contact priority of pools (grass has 1, the robot's feet 0): MuJoCo then uses the pool's friction."""

OBSTACLE_RGBA = {
    "cone": (0.95, 0.45, 0.05, 1.0),
    "tree": (0.40, 0.26, 0.13, 1.0),
    "box": (0.75, 0.62, 0.40, 1.0),
    "wall": (0.70, 0.30, 0.25, 1.0),
    "human": (0.20, 0.30, 0.70, 1.0),
}
SKIN_RGBA = (0.90, 0.72, 0.58, 1.0)


@dataclass(frozen=True)
class Pool:
    """A low-friction patch: `rect` (half sizes (hx, hy), turned by `yaw`) or `disk` (size = (r,))."""

    shape: str
    x: float
    y: float
    yaw: float
    size: tuple[float, ...]
    friction: float

    def __post_init__(self) -> None:
        want = {"rect": 2, "disk": 1}.get(self.shape)
        if want is None or len(self.size) != want:
            raise ConfigError(f"pool shape {self.shape!r} with size {self.size}: expected rect (hx, hy) or disk (r,)")

    def contains(self, xy: np.ndarray, margin_m: float = 0.0) -> np.ndarray:
        """Boolean mask of which points `xy` (N, 2) lie inside the pool grown by `margin_m`."""
        return _inside(self.shape, self.x, self.y, self.yaw, self.size, np.asarray(xy, dtype=float), margin_m)

    @property
    def radius_m(self) -> float:
        """Radius of the smallest circle around the centre that holds the pool."""
        return float(math.hypot(*self.size)) if self.shape == "rect" else float(self.size[0])


@dataclass(frozen=True)
class Obstacle:
    """One obstacle standing on the ground.

    `size` per kind: cone (base radius, height), tree (radius, height), box (hx, hy, height),
    wall (half length, half thickness, height), human (height,). `yaw` turns boxes, walls and humans.
    """

    kind: str
    x: float
    y: float
    yaw: float
    size: tuple[float, ...]

    def __post_init__(self) -> None:
        want = {"cone": 2, "tree": 2, "box": 3, "wall": 3, "human": 1}.get(self.kind)
        if want is None or len(self.size) != want:
            raise ConfigError(
                f"obstacle kind {self.kind!r} with size {self.size}: expected one of {OBSTACLE_KINDS} "
                "with cone/tree (r, h), box/wall (hx, hy, h), human (h,)"
            )

    @property
    def footprint(self) -> tuple[str, tuple[float, ...]]:
        """Ground footprint as (shape, size) in the pool convention: ('disk', (r,)) or ('rect', (hx, hy))."""
        if self.kind in ("cone", "tree"):
            return "disk", (self.size[0],)
        if self.kind == "human":
            return "disk", (0.28 * self.size[0] / 1.75,)
        return "rect", (self.size[0], self.size[1])

    @property
    def radius_m(self) -> float:
        """Radius of the smallest circle around the centre that holds the footprint."""
        shape, size = self.footprint
        return float(math.hypot(*size)) if shape == "rect" else float(size[0])

    @property
    def height_m(self) -> float:
        return float(self.size[-1])

    def contains(self, xy: np.ndarray, margin_m: float = 0.0) -> np.ndarray:
        """Boolean mask of which points `xy` (N, 2) lie inside the footprint grown by `margin_m`."""
        shape, size = self.footprint
        return _inside(shape, self.x, self.y, self.yaw, size, np.asarray(xy, dtype=float), margin_m)


def _inside(
    shape: str, x: float, y: float, yaw: float, size: tuple[float, ...], xy: np.ndarray, margin: float
) -> np.ndarray:
    d = np.atleast_2d(xy) - (x, y)
    if shape == "disk":
        return np.hypot(d[:, 0], d[:, 1]) <= size[0] + margin
    c, s = math.cos(yaw), math.sin(yaw)
    lx = c * d[:, 0] + s * d[:, 1]
    ly = -s * d[:, 0] + c * d[:, 1]
    ex = np.maximum(np.abs(lx) - size[0], 0.0)
    ey = np.maximum(np.abs(ly) - size[1], 0.0)
    return np.hypot(ex, ey) <= margin


@dataclass(frozen=True)
class SceneSpec:
    """A complete scene: square arena of half side `arena_half_m` around the origin, start pose, layout."""

    name: str
    seed: int
    goal_seed: int
    arena_half_m: float
    start: tuple[float, float, float]
    """(x, y, yaw) of the robot's spawn pose, metres and radians."""
    goals: tuple[tuple[float, float], ...]
    """Goals in the order the robot must reach them; the next becomes active on arrival."""
    pools: tuple[Pool, ...] = ()
    obstacles: tuple[Obstacle, ...] = ()
    grass_friction: float = GRASS_FRICTION
    goal_radius_m: float = GOAL_RADIUS_M

    def __post_init__(self) -> None:
        if not self.goals:
            raise ConfigError(f"scene {self.name!r} has no goals; give at least one (x, y)")

    def friction_at(self, xy: np.ndarray) -> np.ndarray:
        """Ground friction at points `xy` (N, 2): the last pool containing a point, else grass."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        mu = np.full(len(xy), self.grass_friction)
        for pool in self.pools:
            mu[pool.contains(xy)] = pool.friction
        return mu

    def on_pool(self, xy: np.ndarray) -> np.ndarray:
        """Boolean mask: which points `xy` (N, 2) lie on pool ground."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        mask = np.zeros(len(xy), dtype=bool)
        for pool in self.pools:
            mask |= pool.contains(xy)
        return mask

    def in_obstacle(self, xy: np.ndarray, margin_m: float = 0.0) -> np.ndarray:
        """Boolean mask: which points lie inside an obstacle footprint grown by `margin_m`."""
        xy = np.atleast_2d(np.asarray(xy, dtype=float))
        mask = np.zeros(len(xy), dtype=bool)
        for obstacle in self.obstacles:
            mask |= obstacle.contains(xy, margin_m)
        return mask

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready form matching schemas/scene.schema.json."""
        return {
            "name": self.name,
            "seed": self.seed,
            "goal_seed": self.goal_seed,
            "arena_half_m": self.arena_half_m,
            "grass_friction": self.grass_friction,
            "goal_radius_m": self.goal_radius_m,
            "start": list(self.start),
            "goals": [list(g) for g in self.goals],
            "pools": [
                {
                    "shape": p.shape,
                    "x": p.x,
                    "y": p.y,
                    "yaw": p.yaw,
                    "size": list(p.size),
                    "friction": p.friction,
                }
                for p in self.pools
            ],
            "obstacles": [
                {"kind": o.kind, "x": o.x, "y": o.y, "yaw": o.yaw, "size": list(o.size)} for o in self.obstacles
            ],
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], where: str = "scene spec") -> SceneSpec:
        """Inverse of to_dict; validates against the scene schema first (ConfigError naming `where`)."""
        validate(dict(data), "scene", where)
        return cls(
            name=str(data["name"]),
            seed=int(data["seed"]),
            goal_seed=int(data["goal_seed"]),
            arena_half_m=float(data["arena_half_m"]),
            grass_friction=float(data.get("grass_friction", GRASS_FRICTION)),
            goal_radius_m=float(data.get("goal_radius_m", GOAL_RADIUS_M)),
            start=tuple(float(v) for v in data["start"]),  # type: ignore[arg-type]
            goals=tuple((float(g[0]), float(g[1])) for g in data["goals"]),
            pools=tuple(
                Pool(
                    str(p["shape"]),
                    float(p["x"]),
                    float(p["y"]),
                    float(p["yaw"]),
                    tuple(float(v) for v in p["size"]),
                    float(p["friction"]),
                )
                for p in data.get("pools", ())
            ),
            obstacles=tuple(
                Obstacle(
                    str(o["kind"]),
                    float(o["x"]),
                    float(o["y"]),
                    float(o["yaw"]),
                    tuple(float(v) for v in o["size"]),
                )
                for o in data.get("obstacles", ())
            ),
        )


def load_scene_spec(path: Path) -> SceneSpec:
    """Read a scene spec JSON file (schemas/scene.schema.json); ConfigError naming the file if invalid."""
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise ConfigError(
            f"{path}: cannot read the scene spec ({exc}); write one with `travdata sim view --write-spec`"
        ) from exc
    return SceneSpec.from_dict(data, where=str(path))


__all__ = [
    "GOAL_RADIUS_M",
    "GRASS_FRICTION",
    "GRASS_RGBA",
    "OBSTACLE_KINDS",
    "OBSTACLE_RGBA",
    "POOL_FRICTION_RANGE",
    "POOL_PRIORITY",
    "POOL_RGBA",
    "POOL_SHAPES",
    "POOL_TOP_M",
    "SKIN_RGBA",
    "Obstacle",
    "Pool",
    "SceneSpec",
    "load_scene_spec",
]
