"""Who drives the robot while recording: a privileged "human" teleoperation stand-in, and planner slots.

A `Demonstrator` is asked at the planner rate (5 Hz) for the velocity command (vx, vy, yaw rate) to track;
it may read the privileged `World` (scene map, pose) and the planner observation.

- `HumanTeleop`: sees the scene map like a person looking at the field. It plans a cost-to-go field to the
  active goal on a grid (obstacles blocked with a safety margin, pools expensive), steers towards a
  look-ahead point on the descending path, and behaves like a human at a joystick: it reacts with a delay
  (the command it issues was decided `reaction_s` ago) and its stick wobbles (Ornstein-Uhlenbeck noise).
- `PolicyDemonstrator`: the slot for the depth-only planner trained later; wraps any `PlannerPolicy` mapping
  the planner observation to a command change, integrated and clamped like the environment does.
- `GreedyDemonstrator`: walks straight at the goal, ignoring obstacles and pools (a baseline).

`make_demonstrator` knows "human", "human-careless" (the same person, but not minding pools: it walks
through them when they lie on the way, which gives the estimator slippery-ground experience) and "greedy".
"""

from __future__ import annotations

import heapq
import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np

from travdata.errors import ConfigError
from travdata.sim.controller import COMMAND_HIGH, COMMAND_LOW
from travdata.sim.scene_spec import SceneSpec
from travdata.sim.world import World


@runtime_checkable
class Demonstrator(Protocol):
    """Produces the command at each planner step."""

    def reset(self, world: World, seed: int) -> None:
        """Start a new run in `world` (already reset); `seed` makes any randomness repeatable."""
        ...

    def command(self, world: World, observation: Mapping[str, np.ndarray] | None) -> np.ndarray:
        """The absolute command (vx m/s, vy m/s, yaw rate rad/s) to track until the next planner step."""
        ...


@runtime_checkable
class PlannerPolicy(Protocol):
    """A trained planner: observation dict (as PlannerEnv builds it) -> command change (3,)."""

    def __call__(self, observation: Mapping[str, np.ndarray]) -> np.ndarray: ...


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


@dataclass(frozen=True)
class TeleopConfig:
    """Behaviour of the human stand-in."""

    resolution_m: float = 0.15
    """Grid cell size of the planning map."""
    obstacle_margin_m: float = 0.45
    """Cells closer than this to an obstacle are blocked (robot half length plus a little)."""
    clearance_m: float = 0.9
    """Cells within this distance of an obstacle cost extra, so paths keep a comfortable gap."""
    pool_margin_m: float = 0.25
    pool_cost: float = 25.0
    """Extra cost per metre walked on (or near) a pool; high enough to go round most pools."""
    lookahead_m: float = 0.9
    max_speed: float = 0.7
    turn_gain: float = 1.6
    reaction_s: float = 0.3
    """Delay between seeing and acting (rounded to planner steps)."""
    noise_std: tuple[float, float, float] = (0.05, 0.03, 0.1)
    """Stationary std of the stick wobble per command axis."""
    noise_tau_s: float = 1.0
    """Correlation time of the wobble."""
    planner_dt_s: float = 0.2


class CostMap:
    """A grid over the arena with traversal costs, and Dijkstra cost-to-go fields to goals."""

    def __init__(self, scene: SceneSpec, cfg: TeleopConfig) -> None:
        self.res = cfg.resolution_m
        self.half = scene.arena_half_m + 1.0
        n = math.ceil(2 * self.half / self.res)
        self.n = n
        centres = -self.half + (np.arange(n) + 0.5) * self.res
        xx, yy = np.meshgrid(centres, centres, indexing="ij")
        pts = np.column_stack([xx.ravel(), yy.ravel()])
        blocked = scene.in_obstacle(pts, cfg.obstacle_margin_m)
        near = scene.in_obstacle(pts, cfg.clearance_m)
        pool = np.zeros(len(pts), dtype=bool)
        for p in scene.pools:
            pool |= p.contains(pts, cfg.pool_margin_m)
        cost = 1.0 + 2.0 * near + cfg.pool_cost * pool
        cost[blocked] = np.inf
        self.cost = cost.reshape(n, n)
        self._fields: dict[tuple[float, float], np.ndarray] = {}

    def cell(self, xy: np.ndarray) -> tuple[int, int]:
        i = int(np.clip((xy[0] + self.half) / self.res, 0, self.n - 1))
        j = int(np.clip((xy[1] + self.half) / self.res, 0, self.n - 1))
        return i, j

    def centre(self, ij: tuple[int, int]) -> np.ndarray:
        return -self.half + (np.asarray(ij, dtype=float) + 0.5) * self.res

    def field(self, goal: tuple[float, float]) -> np.ndarray:
        """Cost-to-go (metres weighted by cell cost) from every cell to `goal`, 8-connected Dijkstra."""
        key = (float(goal[0]), float(goal[1]))
        if key in self._fields:
            return self._fields[key]
        n, cost = self.n, self.cost
        dist = np.full((n, n), np.inf)
        gi, gj = self.cell(np.asarray(goal))
        dist[gi, gj] = 0.0
        heap = [(0.0, gi, gj)]
        steps = [(di, dj, math.hypot(di, dj) * self.res) for di in (-1, 0, 1) for dj in (-1, 0, 1) if di or dj]
        cost_l = cost.tolist()
        dist_l = dist.tolist()
        while heap:
            d, i, j = heapq.heappop(heap)
            if d > dist_l[i][j]:
                continue
            for di, dj, length in steps:
                a, b = i + di, j + dj
                if 0 <= a < n and 0 <= b < n:
                    c = cost_l[a][b]
                    if c == math.inf:
                        continue
                    nd = d + length * 0.5 * (c + cost_l[i][j])
                    if nd < dist_l[a][b]:
                        dist_l[a][b] = nd
                        heapq.heappush(heap, (nd, a, b))
        out = np.asarray(dist_l)
        self._fields[key] = out
        return out

    def path_point(self, xy: np.ndarray, goal: tuple[float, float], lookahead_m: float) -> np.ndarray:
        """Follow steepest descent of the field from `xy` for `lookahead_m` and return where it ends."""
        f = self.field(goal)
        i, j = self.cell(xy)
        if not np.isfinite(f[i, j]):  # inside a margin: step to the best finite neighbour first
            best = None
            for r in range(1, 6):
                win = f[max(0, i - r) : i + r + 1, max(0, j - r) : j + r + 1]
                if np.isfinite(win).any():
                    a, b = np.unravel_index(np.argmin(win), win.shape)
                    best = (max(0, i - r) + int(a), max(0, j - r) + int(b))
                    break
            if best is None:
                return np.asarray(goal, dtype=float)
            i, j = best
        walked = 0.0
        while walked < lookahead_m and f[i, j] > 0.0:
            win = f[max(0, i - 1) : i + 2, max(0, j - 1) : j + 2]
            a, b = np.unravel_index(np.argmin(win), win.shape)
            ni, nj = max(0, i - 1) + int(a), max(0, j - 1) + int(b)
            if (ni, nj) == (i, j):
                break
            walked += self.res * math.hypot(ni - i, nj - j)
            i, j = ni, nj
        if f[i, j] == 0.0:
            return np.asarray(goal, dtype=float)
        return self.centre((i, j))


class HumanTeleop:
    """The privileged human stand-in (see the module docstring)."""

    def __init__(self, config: TeleopConfig = TeleopConfig()) -> None:
        self.config = config
        self._map: CostMap | None = None
        self._scene: SceneSpec | None = None
        self._queue: deque[np.ndarray] = deque()
        self._noise = np.zeros(3)
        self._rng = np.random.default_rng(0)

    def reset(self, world: World, seed: int) -> None:
        if self._scene is not world.scene:
            self._map = CostMap(world.scene, self.config)
            self._scene = world.scene
        delay = max(0, round(self.config.reaction_s / self.config.planner_dt_s))
        self._queue = deque([np.zeros(3)] * delay)
        self._noise = np.zeros(3)
        self._rng = np.random.default_rng(seed)

    def intended(self, world: World) -> np.ndarray:
        """What the person would push the stick to now, before delay and wobble."""
        cfg = self.config
        assert self._map is not None, "call reset(world, seed) first"
        xy = world.base_xy()
        goal = world.goal_xy
        target = self._map.path_point(xy, (float(goal[0]), float(goal[1])), cfg.lookahead_m)
        d = target - xy
        err = _wrap(math.atan2(d[1], d[0]) - world.base_yaw())
        dist_goal = float(np.hypot(*(goal - xy)))
        speed = cfg.max_speed * max(0.0, math.cos(err)) ** 2 * min(1.0, 0.4 + dist_goal / 2.0)
        return np.array([speed, 0.0, cfg.turn_gain * err])

    def command(self, world: World, observation: Mapping[str, np.ndarray] | None) -> np.ndarray:
        cfg = self.config
        self._queue.append(self.intended(world))
        decided = self._queue.popleft()
        a = math.exp(-cfg.planner_dt_s / cfg.noise_tau_s)
        std = np.asarray(cfg.noise_std)
        self._noise = a * self._noise + math.sqrt(1.0 - a * a) * std * self._rng.standard_normal(3)
        return np.clip(decided + self._noise, COMMAND_LOW, COMMAND_HIGH)


class GreedyDemonstrator:
    """Turns towards the goal and walks straight at it: no obstacle or pool avoidance."""

    def reset(self, world: World, seed: int) -> None:
        return None

    def command(self, world: World, observation: Mapping[str, np.ndarray] | None) -> np.ndarray:
        d = world.goal_xy - world.base_xy()
        err = _wrap(math.atan2(d[1], d[0]) - world.base_yaw())
        return np.clip(np.array([0.6 * max(0.0, math.cos(err)), 0.0, 1.5 * err]), COMMAND_LOW, COMMAND_HIGH)


class PolicyDemonstrator:
    """Slot for the depth-only planner: integrates the policy's command changes like PlannerEnv.

    `max_delta` must match the env the policy was trained in. The policy sees the observation the
    recorder builds with `ObservationBuilder`; it must not be None.
    """

    def __init__(self, policy: PlannerPolicy, max_delta: tuple[float, float, float] = (0.2, 0.15, 0.4)):
        self.policy = policy
        self.max_delta = np.asarray(max_delta, dtype=float)
        self._command = np.zeros(3)

    def reset(self, world: World, seed: int) -> None:
        self._command = np.zeros(3)

    def command(self, world: World, observation: Mapping[str, np.ndarray] | None) -> np.ndarray:
        if observation is None:
            raise ConfigError("PolicyDemonstrator needs the planner observation; build it with ObservationBuilder")
        delta = np.clip(np.asarray(self.policy(observation), dtype=float), -self.max_delta, self.max_delta)
        self._command = np.clip(self._command + delta, COMMAND_LOW, COMMAND_HIGH)
        return self._command.copy()


DEMONSTRATORS = ("human", "human-careless", "greedy")
"""Names `make_demonstrator` knows; a trained depth planner plugs in through PolicyDemonstrator."""


def make_demonstrator(name: str) -> Demonstrator:
    """The demonstrator called `name` (one of DEMONSTRATORS)."""
    if name == "human":
        return HumanTeleop()
    if name == "human-careless":
        return HumanTeleop(TeleopConfig(pool_cost=0.0))
    if name == "greedy":
        return GreedyDemonstrator()
    raise ConfigError(
        f"unknown demonstrator {name!r}; choose one of {DEMONSTRATORS} (a trained depth planner plugs in "
        "through PolicyDemonstrator in Python)"
    )


__all__ = [
    "DEMONSTRATORS",
    "CostMap",
    "Demonstrator",
    "GreedyDemonstrator",
    "HumanTeleop",
    "PlannerPolicy",
    "PolicyDemonstrator",
    "TeleopConfig",
    "make_demonstrator",
]
