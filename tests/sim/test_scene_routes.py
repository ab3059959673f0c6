"""Routes that need a detour: the generated scenes' goals cross pools, and a pool-free way round exists."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from travdata.sim.routes import (
    DETOUR_MAX_RATIO,
    DETOUR_MIN_LENGTH_M,
    DETOUR_MIN_POOL_M,
    DETOUR_SHARE,
    ROUTE_CLEARANCE_M,
    check_route,
    scene_routes,
)
from travdata.sim.scene import GOAL_SEEDS, PRESETS, generate_scene
from travdata.sim.scene_spec import Obstacle, Pool, SceneSpec

TEST_SCENES = ("sparse", "dense", "unseen")


def _pool_metres_on_line(spec: SceneSpec, a: np.ndarray, b: np.ndarray) -> float:
    """Independent of the scene module's own measure: 1 cm samples of the line, each checked against the pools."""
    length = float(np.hypot(*(b - a)))
    t = np.linspace(0.0, 1.0, int(length / 0.01) + 1)
    pts = a + t[:, None] * (b - a)
    inside = np.zeros(len(pts), dtype=bool)
    for pool in spec.pools:
        inside |= pool.contains(pts)
    return float(inside.mean()) * length


def _path_keeps_clear(spec: SceneSpec, path: np.ndarray, clearance_m: float) -> bool:
    for a, b in itertools.pairwise(path):
        t = np.linspace(0.0, 1.0, int(np.hypot(*(b - a)) / 0.01) + 2)
        pts = a + t[:, None] * (b - a)
        if any(p.contains(pts, clearance_m).any() for p in spec.pools):
            return False
        if any(o.contains(pts, clearance_m).any() for o in spec.obstacles):
            return False
        if (np.abs(pts) > spec.arena_half_m).any():
            return False
    return True


def _routes(name: str) -> list[tuple[SceneSpec, np.ndarray, np.ndarray]]:
    """(spec, origin, goal) for every goal of every goal sequence, as the scene is walked."""
    from_start = PRESETS[name].detours_from_start
    out = []
    for k in range(len(GOAL_SEEDS)):
        spec = generate_scene(name, None, k)
        goals = np.asarray(spec.goals)
        origins = np.repeat(np.asarray([spec.start[:2]]), len(goals), axis=0)
        if not from_start:
            origins[1:] = goals[:-1]
        out += [(spec, o, g) for o, g in zip(origins, goals, strict=True)]
    return out


def test_test_scenes_measure_routes_from_the_start_and_training_from_the_previous_goal() -> None:
    assert all(PRESETS[name].detours_from_start for name in TEST_SCENES)
    assert not PRESETS["train"].detours_from_start


@pytest.mark.parametrize("name", [*TEST_SCENES, "train"])
def test_most_routes_cross_two_metres_of_pool_and_have_a_short_way_round(name: str) -> None:
    needs_detour = []
    for spec, origin, goal in _routes(name):
        straight = float(np.hypot(*(goal - origin)))
        assert straight >= DETOUR_MIN_LENGTH_M
        route = check_route(spec, tuple(origin), tuple(goal))
        on_pool = _pool_metres_on_line(spec, origin, goal)
        assert route.pool_on_line_m == pytest.approx(on_pool, abs=0.05)
        ok = on_pool >= DETOUR_MIN_POOL_M + 0.05 and bool(route.path)
        if ok:  # the witness path really avoids every pool and obstacle and is short enough
            path = np.asarray(route.path)
            assert np.allclose(path[0], origin) and np.allclose(path[-1], goal)
            assert _path_keeps_clear(spec, path, ROUTE_CLEARANCE_M - 0.01)
            length = float(np.hypot(*np.diff(path, axis=0).T).sum())
            assert length == pytest.approx(route.detour_m)
            ok = length <= DETOUR_MAX_RATIO * straight
        needs_detour.append(ok)
    assert np.mean(needs_detour) >= DETOUR_SHARE, f"{name}: {sum(needs_detour)} of {len(needs_detour)} routes"


@pytest.mark.parametrize("name", TEST_SCENES)
def test_the_benchmarks_first_twenty_test_goals_follow_the_rule(name: str) -> None:
    from travdata.eval.benchmark.evaluation import test_goals

    spec = generate_scene(name)
    routes = [check_route(spec, spec.start[:2], g) for g in test_goals(name, 20)]
    share = np.mean([r.pool_on_line_m >= DETOUR_MIN_POOL_M and r.detour_m <= 1.3 * r.straight_m for r in routes])
    assert share >= DETOUR_SHARE


def test_unseen_scene_keeps_its_walls_and_figures_among_the_pools() -> None:
    spec = generate_scene("unseen")
    kinds = [o.kind for o in spec.obstacles]
    assert kinds.count("wall") == PRESETS["unseen"].n_walls and kinds.count("human") == PRESETS["unseen"].n_humans
    assert len(spec.pools) == PRESETS["unseen"].n_pools


def _corridor(pools: tuple[Pool, ...], obstacles: tuple[Obstacle, ...] = ()) -> SceneSpec:
    return SceneSpec("corridor", 0, 0, 6.0, (-5.0, 0.0, 0.0), ((5.0, 0.0),), pools, obstacles)


def test_a_pool_on_the_line_with_room_around_it_needs_a_detour() -> None:
    spec = _corridor((Pool("disk", 0.0, 0.0, 0.0, (1.5,), 0.08),))
    route = check_route(spec, (-5.0, 0.0), (5.0, 0.0))
    assert route.pool_on_line_m == pytest.approx(3.0, abs=0.03)
    assert route.straight_m == pytest.approx(10.0)
    assert 10.0 < route.detour_m <= 1.3 * route.straight_m
    assert scene_routes(spec, from_start=True)[0] == route


def test_a_pool_spanning_the_arena_leaves_no_pool_free_way() -> None:
    spec = _corridor((Pool("rect", 0.0, 0.0, 0.0, (1.0, 6.5), 0.08),))
    route = check_route(spec, (-5.0, 0.0), (5.0, 0.0))
    assert route.pool_on_line_m == pytest.approx(2.0, abs=0.03)
    assert route.detour_m == np.inf and route.path == ()


def test_walls_beside_a_pool_close_the_short_way_round() -> None:
    pool = Pool("disk", 0.0, 0.0, 0.0, (1.5,), 0.08)
    walls = tuple(Obstacle("wall", 0.0, y, 0.0, (0.5, 2.1, 1.0)) for y in (3.6, -3.6))  # pool edge to arena edge
    open_route = check_route(_corridor((pool,)), (-5.0, 0.0), (5.0, 0.0))
    walled = check_route(_corridor((pool,), walls), (-5.0, 0.0), (5.0, 0.0))
    assert open_route.path and not walled.path
