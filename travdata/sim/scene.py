"""Navigation scene specs (grass, low-friction pools, obstacles, goals), their seeded generator and MJCF.

A scene is a frozen `SceneSpec`: plain numbers, JSON-ready (`to_dict` / `from_dict`, checked against
`schemas/scene.schema.json`), generated deterministically from a preset name and a seed by `generate_scene`.
The presets follow the paper: a training scene and three test scenes (sparse obstacles, dense obstacles,
unseen obstacles with walls and standing human-like figures). `travdata.sim.scene_mjcf` turns a spec into the
MJCF fragments `travdata.sim.world` splices into the robot's model; nothing here imports MuJoCo.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from travdata.errors import ConfigError
from travdata.schemas import validate

SCENE_NAMES = ("train", "sparse", "dense", "unseen")
"""Preset names accepted by `generate_scene`."""

OBSTACLE_KINDS = ("cone", "tree", "box", "wall", "human")
"""cone, tree (cylinder trunk) and box appear in every scene; wall and human only in the unseen scene."""

POOL_SHAPES = ("rect", "disk")

GOAL_SEEDS = (101, 202, 303, 404, 505)
"""The fixed goal-seed list: evaluation runs use goal sequence `goal_index` of this list."""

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

ROUTE_CLEARANCE_M = 0.3
"""Gap a checked route keeps from pools, obstacles and the arena edge (about the robot's half length)."""
DETOUR_MIN_POOL_M = 2.0
"""A route "needs a detour" when its straight line crosses at least this much pool ground..."""
DETOUR_MAX_RATIO = 1.3
"""...a pool-free path at most this many times the straight length exists..."""
DETOUR_MIN_LENGTH_M = 3.0
"""...and start and goal are at least this far apart."""
DETOUR_SHARE = 0.7
"""Share of a scene's routes (test goals from the start; training goal segments) built to need a detour."""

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


@dataclass(frozen=True)
class ScenePreset:
    """How many of each thing a preset scene holds; `kinds` are the obstacle kinds drawn from uniformly."""

    default_seed: int
    arena_half_m: float
    n_pools: int
    n_obstacles: int
    kinds: tuple[str, ...] = ("cone", "tree", "box")
    n_walls: int = 0
    n_humans: int = 0
    n_goals: int = 5
    pool_radius_m: tuple[float, float] = (1.1, 2.0)
    """Range of disk radii and rectangle half sizes; above 1 m so a straight line can cross 2 m of one pool."""
    pool_ring_m: tuple[float, float] | None = None
    """Test scenes: pool centres lie this far from the start, spread over all directions, so that routes from
    the start to goals behind them cross pools. None: anywhere in the arena (the training scene)."""
    detours_from_start: bool = True
    """Which routes must need a detour: start -> each goal (test scenes, whose episodes all begin at the start)
    or each goal segment previous goal -> goal (the training scene, walked as one sequence)."""


PRESETS: dict[str, ScenePreset] = {
    "train": ScenePreset(default_seed=0, arena_half_m=12.0, n_pools=8, n_obstacles=28, detours_from_start=False),
    "sparse": ScenePreset(default_seed=1, arena_half_m=10.0, n_pools=6, n_obstacles=10, pool_ring_m=(2.6, 6.0)),
    "dense": ScenePreset(default_seed=2, arena_half_m=10.0, n_pools=6, n_obstacles=55, pool_ring_m=(2.6, 6.0)),
    "unseen": ScenePreset(
        default_seed=3, arena_half_m=10.0, n_pools=6, n_obstacles=10, n_walls=6, n_humans=8, pool_ring_m=(2.6, 6.0)
    ),
}
"""The paper's four scenes; seeds are defaults, any seed gives a different but equally built scene."""

_START_CLEAR_M = 1.5
_OBSTACLE_GAP_M = 0.6
_GOAL_OBSTACLE_CLEAR_M = 0.9
_GOAL_POOL_CLEAR_M = 0.6
_GOAL_MIN_STEP_M = 4.0
_GOAL_MARGIN_M = 1.5
_GOAL_TRIES = 2000
"""Candidate spots drawn per goal."""


@functools.lru_cache(maxsize=64)
def generate_scene(name: str, seed: int | None = None, goal_index: int = 0) -> SceneSpec:
    """Build preset scene `name` from `seed` (default: the preset's) with goals from GOAL_SEEDS[goal_index].

    The layout depends only on (name, seed) and the goals only on (layout, goal seed), so the same arguments
    always give the same scene and benchmark runs can share goal sequences across methods. Goals are drawn so
    that their routes need a detour (`check_route`): from the start in the test scenes, from the previous goal
    in the training scene; a goal slot where no such spot turns up takes a plain goal instead. Specs are
    immutable, so repeated calls return the cached spec.
    """
    if name not in PRESETS:
        raise ConfigError(f"unknown scene {name!r}; choose one of {SCENE_NAMES}")
    if not 0 <= goal_index < len(GOAL_SEEDS):
        raise ConfigError(f"goal_index {goal_index} out of range; GOAL_SEEDS has {len(GOAL_SEEDS)} entries")
    preset = PRESETS[name]
    seed = preset.default_seed if seed is None else int(seed)
    layout = _generate_layout(name, seed)
    goal_rng = np.random.default_rng([GOAL_SEEDS[goal_index], SCENE_NAMES.index(name)])
    goals = _sample_goals(layout, preset, goal_rng)
    return dataclasses.replace(layout, goal_seed=GOAL_SEEDS[goal_index], goals=goals)


@functools.lru_cache(maxsize=16)
def _generate_layout(name: str, seed: int) -> SceneSpec:
    """Pools and obstacles of preset `name` from `seed`, with a placeholder goal at the start."""
    preset = PRESETS[name]
    rng = np.random.default_rng([SCENE_NAMES.index(name), seed])
    half = preset.arena_half_m
    start = (0.0, 0.0, 0.0)

    pools: list[Pool] = []
    base_angle = float(rng.uniform(-np.pi, np.pi))
    for k in range(preset.n_pools):
        for _try in range(200):
            if preset.pool_ring_m is None:
                x, y = rng.uniform(-half + 1.0, half - 1.0, size=2)
            else:
                angle = base_angle + 2 * np.pi * (k + rng.uniform(-0.3, 0.3)) / preset.n_pools
                r = rng.uniform(*preset.pool_ring_m)
                x, y = r * math.cos(angle), r * math.sin(angle)
            friction = float(rng.uniform(*POOL_FRICTION_RANGE))
            if rng.random() < 0.5:
                pool = Pool("disk", float(x), float(y), 0.0, (float(rng.uniform(*preset.pool_radius_m)),), friction)
            else:
                hx, hy = rng.uniform(preset.pool_radius_m[0], preset.pool_radius_m[1], size=2)
                pool = Pool(
                    "rect",
                    float(x),
                    float(y),
                    float(rng.uniform(-np.pi, np.pi)),
                    (float(hx), float(hy)),
                    friction,
                )
            if not pool.contains(np.array([start[:2]]), _START_CLEAR_M)[0]:
                pools.append(pool)
                break
        else:
            raise ConfigError(f"scene {name!r} seed {seed}: no room for pool {len(pools)}; try another seed")

    kinds = [str(k) for k in rng.choice(preset.kinds, size=preset.n_obstacles)]
    kinds += ["wall"] * preset.n_walls + ["human"] * preset.n_humans
    obstacles: list[Obstacle] = []
    for kind in kinds:
        for _try in range(500):
            obstacle = _random_obstacle(kind, rng, half)
            centre = np.array([[obstacle.x, obstacle.y]])
            if math.hypot(obstacle.x - start[0], obstacle.y - start[1]) < _START_CLEAR_M + obstacle.radius_m:
                continue
            if any(p.contains(centre, obstacle.radius_m)[0] for p in pools):
                continue
            if any(
                math.hypot(obstacle.x - o.x, obstacle.y - o.y) < obstacle.radius_m + o.radius_m + _OBSTACLE_GAP_M
                for o in obstacles
            ):
                continue
            obstacles.append(obstacle)
            break
        else:
            raise ConfigError(
                f"scene {name!r} seed {seed}: no room for obstacle {len(obstacles)} ({kind}); try another seed"
            )
    return SceneSpec(name, seed, 0, half, start, ((0.0, 0.0),), tuple(pools), tuple(obstacles))


def _random_obstacle(kind: str, rng: np.random.Generator, half: float) -> Obstacle:
    x, y = (float(v) for v in rng.uniform(-half + 0.5, half - 0.5, size=2))
    yaw = float(rng.uniform(-np.pi, np.pi))
    if kind == "cone":
        size: tuple[float, ...] = (float(rng.uniform(0.15, 0.25)), float(rng.uniform(0.4, 0.7)))
    elif kind == "tree":
        size = (float(rng.uniform(0.10, 0.25)), float(rng.uniform(1.5, 3.0)))
    elif kind == "box":
        size = (float(rng.uniform(0.2, 0.5)), float(rng.uniform(0.2, 0.5)), float(rng.uniform(0.3, 0.8)))
    elif kind == "wall":
        size = (float(rng.uniform(1.0, 2.0)), 0.08, float(rng.uniform(0.8, 1.2)))
    else:
        size = (float(rng.uniform(1.6, 1.85)),)
    return Obstacle(kind, x, y, yaw, size)


def _goal_spots(layout: SceneSpec, xy: np.ndarray, prev: tuple[float, float]) -> np.ndarray:
    """Which candidate goals `xy` (N, 2) are far enough from `prev` and the start and clear of everything."""
    ok = np.hypot(*(xy - prev).T) >= _GOAL_MIN_STEP_M
    ok &= np.hypot(*(xy - layout.start[:2]).T) >= DETOUR_MIN_LENGTH_M
    ok &= ~layout.in_obstacle(xy, _GOAL_OBSTACLE_CLEAR_M)
    for pool in layout.pools:
        ok &= ~pool.contains(xy, _GOAL_POOL_CLEAR_M)
    return ok


def _sample_goals(layout: SceneSpec, preset: ScenePreset, rng: np.random.Generator) -> tuple[tuple[float, float], ...]:
    lim = layout.arena_half_m - _GOAL_MARGIN_M
    goals: list[tuple[float, float]] = []
    prev = (layout.start[0], layout.start[1])
    for _ in range(preset.n_goals):
        origin = (layout.start[0], layout.start[1]) if preset.detours_from_start else prev
        grid = _route_grid(layout, origin)
        candidates = rng.uniform(-lim, lim, size=(_GOAL_TRIES, 2))
        spots = candidates[_goal_spots(layout, candidates, prev)]
        if not len(spots):
            raise ConfigError(f"scene {layout.name!r} seed {layout.seed}: no free spot for goal {len(goals)}")
        promising = spots[grid.may_need_detour(spots)]
        chosen = next(
            (g for g in map(tuple, promising) if route_needs_detour(grid.check(g))),
            tuple(spots[0]),  # no route needing a detour from here: a plain goal
        )
        goals.append((float(chosen[0]), float(chosen[1])))
        prev = goals[-1]
    return tuple(goals)


# --------------------------------------------------------------------------------------------- routes


@dataclass(frozen=True)
class RouteCheck:
    """How a straight route from `start` to `goal` meets the pools, and the shortest pool-free way round."""

    start: tuple[float, float]
    goal: tuple[float, float]
    straight_m: float
    """Length of the straight line."""
    pool_on_line_m: float
    """Length of the straight line that lies on pool ground."""
    detour_m: float
    """Length of `path`; inf when no pool-free path keeps ROUTE_CLEARANCE_M from pools and obstacles."""
    path: tuple[tuple[float, float], ...]
    """A pool- and obstacle-free polyline from start to goal (grid shortest path, shortcut); () if none."""


def route_needs_detour(route: RouteCheck) -> bool:
    """The scene rule: >= 2 m of pool on the line, a pool-free path <= 1.3x as long, >= 3 m start to goal."""
    return (
        route.straight_m >= DETOUR_MIN_LENGTH_M
        and route.pool_on_line_m >= DETOUR_MIN_POOL_M
        and route.detour_m <= DETOUR_MAX_RATIO * route.straight_m
    )


def pool_length_on_segment(
    spec: SceneSpec, a: tuple[float, float], b: tuple[float, float], step_m: float = 0.02
) -> float:
    """Metres of the segment a -> b lying on pool ground (midpoint rule with `step_m` pieces)."""
    pa, pb = np.asarray(a, float), np.asarray(b, float)
    length = float(np.hypot(*(pb - pa)))
    n = max(1, math.ceil(length / step_m))
    t = (np.arange(n) + 0.5) / n
    return float(spec.on_pool(pa + t[:, None] * (pb - pa)).sum()) * length / n


def segment_is_clear(spec: SceneSpec, a: np.ndarray, b: np.ndarray, clearance_m: float = ROUTE_CLEARANCE_M) -> bool:
    """Whether points every 2 cm along a -> b keep `clearance_m` from pools, obstacles and the arena edge."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = max(2, math.ceil(float(np.hypot(*(b - a))) / 0.02) + 1)
    pts = a + np.linspace(0.0, 1.0, n)[:, None] * (b - a)
    if (np.abs(pts) > spec.arena_half_m - clearance_m).any():
        return False
    if any(p.contains(pts, clearance_m).any() for p in spec.pools):
        return False
    return not spec.in_obstacle(pts, clearance_m).any()


_ROUTE_CELL_M = 0.2
_MOVES = tuple((di, dj) for di in range(-2, 3) for dj in range(-2, 3) if math.gcd(abs(di), abs(dj)) == 1)
"""The 16 grid moves (king and knight moves): paths within ~3 % of any-angle length."""


class _RouteGrid:
    """Shortest pool-free path lengths from one origin over a grid of the arena (a 16-move Dijkstra field).

    Cells are blocked within ROUTE_CLEARANCE_M (plus half a cell) of a pool, an obstacle or the arena edge.
    The grid's lengths only preselect candidates; `check` walks the grid path back, shortens it by string
    pulling and keeps it only if every piece passes `segment_is_clear` on the true shapes.
    """

    def __init__(self, spec: SceneSpec, origin: tuple[float, float]) -> None:
        self.spec = spec
        self.origin = (float(origin[0]), float(origin[1]))
        half, cell = spec.arena_half_m, _ROUTE_CELL_M
        n = math.ceil(2 * half / cell)
        self.n = n
        centres = -half + (np.arange(n) + 0.5) * cell
        xx, yy = np.meshgrid(centres, centres, indexing="ij")
        pts = np.column_stack([xx.ravel(), yy.ravel()])
        grow = ROUTE_CLEARANCE_M + 0.5 * cell
        blocked = spec.in_obstacle(pts, grow) | (np.abs(pts) > half - ROUTE_CLEARANCE_M).any(axis=1)
        for pool in spec.pools:
            blocked |= pool.contains(pts, grow)
        self.centres = pts.reshape(n, n, 2)
        penalty = np.where(blocked, np.inf, 0.0).reshape(n, n)
        dist = np.full((n, n), np.inf)
        i0, j0 = self.cell(self.origin)
        if np.isfinite(penalty[i0, j0]):
            dist[i0, j0] = float(np.hypot(*(self.centres[i0, j0] - self.origin)))
        weights = [cell * math.hypot(di, dj) for di, dj in _MOVES]
        while True:  # Bellman-Ford sweeps until nothing improves (a few dozen on these arenas)
            before = dist.copy()
            for (di, dj), w in zip(_MOVES, weights, strict=True):
                tgt = (slice(max(di, 0), n + min(di, 0)), slice(max(dj, 0), n + min(dj, 0)))
                src = (slice(max(-di, 0), n - max(di, 0)), slice(max(-dj, 0), n - max(dj, 0)))
                np.minimum(dist[tgt], dist[src] + w + penalty[tgt], out=dist[tgt])
            if np.array_equal(before, dist):
                break
        self.dist = dist
        self._weights = weights

    def cell(self, xy: tuple[float, float]) -> tuple[int, int]:
        half = self.spec.arena_half_m
        i = int(np.clip((xy[0] + half) / _ROUTE_CELL_M, 0, self.n - 1))
        j = int(np.clip((xy[1] + half) / _ROUTE_CELL_M, 0, self.n - 1))
        return i, j

    def grid_length(self, xy: np.ndarray) -> np.ndarray:
        """Grid path lengths (N,) from the origin to points `xy` (N, 2); inf where unreachable."""
        xy = np.atleast_2d(xy)
        idx = np.clip(((xy + self.spec.arena_half_m) / _ROUTE_CELL_M).astype(int), 0, self.n - 1)
        return self.dist[idx[:, 0], idx[:, 1]] + np.hypot(*(self.centres[idx[:, 0], idx[:, 1]] - xy).T)

    def may_need_detour(self, xy: np.ndarray) -> np.ndarray:
        """Cheap preselection (N,) for points `xy` (N, 2): long enough, and the grid path is not too long."""
        straight = np.hypot(*(np.atleast_2d(xy) - self.origin).T)
        # the 16-move grid path runs up to ~3 % (plus a cell) longer than the shortcut path `check` measures
        slack = 1.03 * DETOUR_MAX_RATIO * straight + _ROUTE_CELL_M
        return (straight >= DETOUR_MIN_LENGTH_M) & (self.grid_length(xy) <= slack)

    def check(self, goal: tuple[float, float]) -> RouteCheck:
        """The route from the origin to `goal` (its witness path only when the grid finds one)."""
        goal = (float(goal[0]), float(goal[1]))
        straight = float(math.hypot(goal[0] - self.origin[0], goal[1] - self.origin[1]))
        on_pool = pool_length_on_segment(self.spec, self.origin, goal)
        cheap = RouteCheck(self.origin, goal, straight, on_pool, math.inf, ())
        if on_pool < DETOUR_MIN_POOL_M or not self.may_need_detour(np.asarray(goal))[0]:
            return cheap  # the rule fails already
        path = self._shortcut(self._walk_back(*self.cell(goal), goal))
        pieces = itertools.pairwise(path)
        if not all(segment_is_clear(self.spec, np.asarray(a), np.asarray(b)) for a, b in pieces):
            return cheap
        length = float(np.sum(np.hypot(*np.diff(np.asarray(path), axis=0).T)))
        return dataclasses.replace(cheap, detour_m=length, path=tuple(path))

    def _walk_back(self, i: int, j: int, goal: tuple[float, float]) -> list[tuple[float, float]]:
        cells = [(i, j)]
        i0, j0 = self.cell(self.origin)
        while (i, j) != (i0, j0):
            best, best_val = (i, j), self.dist[i, j]
            for (di, dj), w in zip(_MOVES, self._weights, strict=True):
                a, b = i - di, j - dj
                if 0 <= a < self.n and 0 <= b < self.n and self.dist[a, b] + w <= best_val + 1e-9:
                    best, best_val = (a, b), self.dist[a, b] + w
            if best == (i, j):
                break
            i, j = best
            cells.append(best)
        pts = [self.origin, *(tuple(float(v) for v in self.centres[c]) for c in reversed(cells)), goal]
        return [(float(x), float(y)) for x, y in pts]

    def _shortcut(self, path: list[tuple[float, float]]) -> list[tuple[float, float]]:
        """Greedy string pulling: from each kept point, jump to the farthest later point in clear view."""
        out = [path[0]]
        k = 0
        while k < len(path) - 1:
            nxt = k + 1
            for m in range(len(path) - 1, k + 1, -1):
                if segment_is_clear(self.spec, np.asarray(path[k]), np.asarray(path[m])):
                    nxt = m
                    break
            out.append(path[nxt])
            k = nxt
        return out


@functools.lru_cache(maxsize=32)
def _route_grid(spec: SceneSpec, origin: tuple[float, float]) -> _RouteGrid:
    return _RouteGrid(spec, origin)


def check_route(spec: SceneSpec, start: tuple[float, float], goal: tuple[float, float]) -> RouteCheck:
    """Measure the route start -> goal in `spec`: straight length, pool on the line, shortest pool-free path.

    The pool-free path keeps ROUTE_CLEARANCE_M from pools, obstacles and the arena edge; it is searched on a
    0.2 m grid (16 moves) and shortened by string pulling, and only computed when the other two parts of the
    detour rule hold and the grid's length passes (otherwise `detour_m` is inf and `path` empty).
    """
    return _route_grid(spec, (float(start[0]), float(start[1]))).check(goal)


def scene_routes(spec: SceneSpec, from_start: bool) -> list[RouteCheck]:
    """Every goal's route: from the start (`from_start`, how test episodes run) or from the previous goal."""
    origins = [spec.start[:2]] * len(spec.goals) if from_start else [spec.start[:2], *spec.goals[:-1]]
    return [check_route(spec, o, g) for o, g in zip(origins, spec.goals, strict=True)]


__all__ = [
    "DETOUR_MAX_RATIO",
    "DETOUR_MIN_LENGTH_M",
    "DETOUR_MIN_POOL_M",
    "DETOUR_SHARE",
    "GOAL_RADIUS_M",
    "GOAL_SEEDS",
    "GRASS_FRICTION",
    "GRASS_RGBA",
    "OBSTACLE_KINDS",
    "POOL_FRICTION_RANGE",
    "POOL_PRIORITY",
    "POOL_RGBA",
    "PRESETS",
    "ROUTE_CLEARANCE_M",
    "SCENE_NAMES",
    "Obstacle",
    "Pool",
    "RouteCheck",
    "ScenePreset",
    "SceneSpec",
    "check_route",
    "generate_scene",
    "load_scene_spec",
    "pool_length_on_segment",
    "route_needs_detour",
    "scene_routes",
    "segment_is_clear",
]
