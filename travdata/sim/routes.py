"""Routes through a scene: how a straight line from start to goal meets the pools, and the shortest way round.

Issue 13's rule for test goals and training goal segments: a route "needs a detour" when its straight line
crosses at least DETOUR_MIN_POOL_M of pool, a pool-free path at most DETOUR_MAX_RATIO times the straight length
exists, and the two ends are at least DETOUR_MIN_LENGTH_M apart. `travdata.sim.scene` draws goals with it and a
scene test checks it on every generated scene.
"""

from __future__ import annotations

import dataclasses
import functools
import itertools
import math
from dataclasses import dataclass

import numpy as np

from travdata.sim.scene_spec import SceneSpec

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


class RouteGrid:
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
def route_grid(spec: SceneSpec, origin: tuple[float, float]) -> RouteGrid:
    """The (cached) route grid of `spec` from `origin`; the goal sampler asks one grid about many candidates."""
    return RouteGrid(spec, origin)


def check_route(spec: SceneSpec, start: tuple[float, float], goal: tuple[float, float]) -> RouteCheck:
    """Measure the route start -> goal in `spec`: straight length, pool on the line, shortest pool-free path.

    The pool-free path keeps ROUTE_CLEARANCE_M from pools, obstacles and the arena edge; it is searched on a
    0.2 m grid (16 moves) and shortened by string pulling, and only computed when the other two parts of the
    detour rule hold and the grid's length passes (otherwise `detour_m` is inf and `path` empty).
    """
    return route_grid(spec, (float(start[0]), float(start[1]))).check(goal)


def scene_routes(spec: SceneSpec, from_start: bool) -> list[RouteCheck]:
    """Every goal's route: from the start (`from_start`, how test episodes run) or from the previous goal."""
    origins = [spec.start[:2]] * len(spec.goals) if from_start else [spec.start[:2], *spec.goals[:-1]]
    return [check_route(spec, o, g) for o, g in zip(origins, spec.goals, strict=True)]


__all__ = [
    "DETOUR_MAX_RATIO",
    "DETOUR_MIN_LENGTH_M",
    "DETOUR_MIN_POOL_M",
    "DETOUR_SHARE",
    "ROUTE_CLEARANCE_M",
    "RouteCheck",
    "RouteGrid",
    "check_route",
    "pool_length_on_segment",
    "route_grid",
    "route_needs_detour",
    "scene_routes",
    "segment_is_clear",
]
