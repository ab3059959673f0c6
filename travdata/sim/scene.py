"""The paper's navigation scenes generated from a preset name and a seed (`generate_scene`).

The presets follow the paper: a training scene and three test scenes (sparse obstacles, dense obstacles,
unseen obstacles with walls and standing human-like figures). A scene is a frozen `SceneSpec`
(`travdata.sim.scene_spec`), generated deterministically; goals are drawn so that their routes need a detour
(`travdata.sim.routes`). The spec and route names are importable from here as well, as before the split.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

import numpy as np

from travdata.errors import ConfigError
from travdata.sim.routes import (
    DETOUR_MAX_RATIO,
    DETOUR_MIN_LENGTH_M,
    DETOUR_MIN_POOL_M,
    DETOUR_SHARE,
    ROUTE_CLEARANCE_M,
    RouteCheck,
    check_route,
    pool_length_on_segment,
    route_grid,
    route_needs_detour,
    scene_routes,
    segment_is_clear,
)
from travdata.sim.scene_spec import (
    GOAL_RADIUS_M,
    GRASS_FRICTION,
    GRASS_RGBA,
    OBSTACLE_KINDS,
    POOL_FRICTION_RANGE,
    POOL_PRIORITY,
    POOL_RGBA,
    Obstacle,
    Pool,
    SceneSpec,
    load_scene_spec,
)

SCENE_NAMES = ("train", "sparse", "dense", "unseen")
"""Preset names accepted by `generate_scene`."""

GOAL_SEEDS = (101, 202, 303, 404, 505)
"""The fixed goal-seed list: evaluation runs use goal sequence `goal_index` of this list."""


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
        grid = route_grid(layout, origin)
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
