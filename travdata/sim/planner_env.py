"""The 5 Hz navigation-planner environment (Gymnasium): command changes in, RGB-D history and state out.

Follows the paper's planner POMDP. The action is the change of the velocity command, clamped to
`max_delta` and then to the controller's command bounds (so the action actually applied may be smaller; it
is returned in `info["action"]` and becomes the next `prev_action`). One step runs `control_per_step`
controller periods of 20 ms (10 at 5 Hz) with physics, then renders the head camera once. A step always
runs its full 1/5 s, also when it reaches the last goal (so its end is a 5 Hz frame of a recorded log);
only a fall cuts it short.

Actions come in one of two scales, the same command change either way:

- physical (the constructor's default, what the recorder, demonstrators, depth planner and benchmark step):
  a command change in [-max_delta, max_delta], i.e. vx in [-0.2, 0.2] m/s, vy in [-0.15, 0.15] m/s and yaw
  rate in [-0.4, 0.4] rad/s per step with the default `PlannerEnvConfig.max_delta`;
- normalised (``normalize_actions=True``, the default of ``gymnasium.make("travdata/Planner-v0")``): a in
  [-1, 1]^3, mapped affinely onto those bounds, command change = low + (a + 1) / 2 * (high - low) with
  low = -max_delta and high = max_delta (so a * max_delta; a = 1 is exactly the high bound).

Observations, ``info["action"]`` and ``info["command"]`` are physical in both scales.

Observation (a Dict): ``depth`` (m, H, W) metres or its embedding, ``rgb`` (n, H, W, 3) uint8 or its
embedding, ``velocity`` measured body (vx, vy, yaw rate), ``prev_action`` (3,), ``goal`` the vector to
the active goal in the body frame (2,). Encoders are pluggable through the `FrameEncoder` protocol.

Reward: `travdata.io.planner_reward`, the same function `travdata relabel rewards` applies to a recorded
log, from the base pose at the step's start and end, the goal active at its start, the arrival and collision
flags of its control periods, and T from an optional `TerrainCost` hook evaluated at the step's start (the
state of the frame the step leaves and the command it tracks, as a dataset row holds them). Terms are in
``info["reward_terms"]``; weights in `PlannerEnvConfig.weights` (default: the paper's Stage 3-4 weights,
no collision term; Stage 2 uses `STAGE2_WEIGHTS`).

Render modes (``render_mode`` at construction; ``render()`` returns None with a warning without one, as
Gymnasium's own environments do): ``rgb_array`` the last head-camera colour frame (H, W, 3) uint8, the
image the observation's newest ``rgb`` holds; ``depth_array`` its depth (H, W) float32 metres, 0 where
invalid; ``rgb_array_topdown`` a GL-free map of the arena with the goals, the path so far and the robot
(`travdata.sim.view.TopDownMap`); ``rgb_array_chase`` a third-person view from behind and above the robot,
ray-cast GL-free (`travdata.sim.camera.ChaseCamera`). Importing `travdata.sim` registers
`make_planner_env` as ``travdata/Planner-v0`` (`travdata.sim.registration`).
"""

from __future__ import annotations

import dataclasses
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, ClassVar, Protocol, runtime_checkable

import gymnasium as gym
import numpy as np

from travdata.errors import ConfigError
from travdata.io.planner_reward import STAGE2_WEIGHTS, PlannerRewardWeights, combine, step_terms
from travdata.sim.camera import DEFAULT_CAMERA, CameraConfig, ChaseCamera, ChaseViewConfig, RGBDFrame
from travdata.sim.controller import COMMAND_HIGH, COMMAND_LOW
from travdata.sim.scene import SceneSpec, generate_scene
from travdata.sim.view import TopDownMap
from travdata.sim.world import StepTruth, World

PLANNER_HZ = 5.0
RENDER_MODES = ("rgb_array", "depth_array", "rgb_array_topdown", "rgb_array_chase")
"""Values of `PlannerEnv`'s ``render_mode`` (see the module docstring)."""
RewardWeights = PlannerRewardWeights
"""The planner reward's weights (one class, `travdata.io.planner_reward.PlannerRewardWeights`)."""


@runtime_checkable
class FrameEncoder(Protocol):
    """Maps a stack of frames to an embedding, e.g. a frozen CNN (``phi_depth`` / ``phi_rgb`` of the paper).

    `output_shape` is given the stack's shape (k, H, W) or (k, H, W, 3) and returns the embedding's shape;
    `__call__` takes the stack (float32 metres for depth, uint8 for colour) and returns a float32 array.
    """

    def output_shape(self, input_shape: tuple[int, ...]) -> tuple[int, ...]: ...

    def __call__(self, frames: np.ndarray) -> np.ndarray: ...


TerrainCost = Callable[[World, np.ndarray], float]
"""Hook returning the traversability cost T of the current state (it may read `world.controller`,
`world.data`, `world.truth`) under `command`, the command (vx, vy, yaw rate) the coming step tracks; the
step's r_terrain = -T. It is called once at the start of every step."""


def pool_oracle_cost(world: World, command: np.ndarray | None = None) -> float:
    """A privileged stand-in for the estimator: T = 1 on pool ground, 0 on grass (for tests and baselines)."""
    truth = world.truth
    return 1.0 if truth is not None and truth.on_pool else 0.0


@dataclass(frozen=True)
class PlannerEnvConfig:
    """Everything that defines a planner environment instance."""

    scene: str = "train"
    seed: int | None = None
    """Scene layout seed (None: the preset's default)."""
    goal_index: int = 0
    """Which entry of GOAL_SEEDS gives the goal sequence (reset(options={"goal_index": k}) overrides)."""
    camera: CameraConfig = DEFAULT_CAMERA
    n_depth: int = 4
    """Depth frames in the observation (the paper's m + 1)."""
    n_rgb: int = 1
    """Colour frames in the observation (n + 1); 0 drops colour."""
    max_delta: tuple[float, float, float] = (0.2, 0.15, 0.4)
    """Largest command change per planner step (vx m/s, vy m/s, yaw rate rad/s)."""
    control_per_step: int = 10
    """Controller periods (20 ms) per planner step: 10 gives 5 Hz."""
    episode_s: float = 120.0
    """Truncation after this much simulated time."""
    weights: PlannerRewardWeights = field(default_factory=PlannerRewardWeights)
    """Reward weights; default the paper's Stages 3-4 (no collision term)."""

    def __post_init__(self) -> None:
        if self.n_depth < 1 or self.n_rgb < 0:
            raise ConfigError(f"n_depth must be >= 1 and n_rgb >= 0, got {self.n_depth}, {self.n_rgb}")
        if self.control_per_step < 1:
            raise ConfigError(f"control_per_step must be >= 1, got {self.control_per_step}")
        if any(d <= 0 for d in self.max_delta):
            raise ConfigError(f"max_delta entries must be positive, got {self.max_delta}")


def goal_in_body(world: World) -> np.ndarray:
    """Vector from the base to the active goal, rotated into the body (yaw) frame, metres."""
    d = world.goal_xy - world.base_xy()
    yaw = world.base_yaw()
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([c * d[0] + s * d[1], -s * d[0] + c * d[1]])


class ObservationBuilder:
    """Keeps the frame histories and assembles observations; shared by the env and the recorder."""

    def __init__(
        self,
        config: PlannerEnvConfig,
        depth_encoder: FrameEncoder | None = None,
        rgb_encoder: FrameEncoder | None = None,
    ) -> None:
        self.config = config
        self.depth_encoder = depth_encoder
        self.rgb_encoder = rgb_encoder
        h, w = config.camera.height, config.camera.width
        self._depth: deque[np.ndarray] = deque(maxlen=config.n_depth)
        self._rgb: deque[np.ndarray] = deque(maxlen=max(config.n_rgb, 1))
        depth_shape = (config.n_depth, h, w)
        rgb_shape = (config.n_rgb, h, w, 3)
        spaces: dict[str, gym.Space] = {}
        if depth_encoder is None:
            spaces["depth"] = gym.spaces.Box(0.0, config.camera.max_depth_m, depth_shape, np.float32)
        else:
            spaces["depth"] = gym.spaces.Box(-np.inf, np.inf, depth_encoder.output_shape(depth_shape), np.float32)
        if config.n_rgb:
            if rgb_encoder is None:
                spaces["rgb"] = gym.spaces.Box(0, 255, rgb_shape, np.uint8)
            else:
                spaces["rgb"] = gym.spaces.Box(-np.inf, np.inf, rgb_encoder.output_shape(rgb_shape), np.float32)
        spaces["velocity"] = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
        spaces["prev_action"] = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
        spaces["goal"] = gym.spaces.Box(-np.inf, np.inf, (2,), np.float32)
        self.space = gym.spaces.Dict(spaces)

    def reset(self, frame: RGBDFrame) -> None:
        """Fill the histories with `frame` (the robot has seen nothing else yet)."""
        self._depth.clear()
        self._rgb.clear()
        for _ in range(self._depth.maxlen or 1):
            self._depth.append(frame.depth_m)
        for _ in range(self._rgb.maxlen or 1):
            self._rgb.append(frame.rgb)

    def push(self, frame: RGBDFrame) -> None:
        self._depth.append(frame.depth_m)
        self._rgb.append(frame.rgb)

    def build(self, world: World, prev_action: np.ndarray) -> dict[str, np.ndarray]:
        """The observation dict for the current state (newest frame last in each stack)."""
        depth = np.stack(self._depth)
        obs: dict[str, np.ndarray] = {
            "depth": depth if self.depth_encoder is None else np.asarray(self.depth_encoder(depth), np.float32)
        }
        if self.config.n_rgb:
            rgb = np.stack(self._rgb)
            obs["rgb"] = rgb if self.rgb_encoder is None else np.asarray(self.rgb_encoder(rgb), np.float32)
        obs["velocity"] = world.body_velocity().astype(np.float32)
        obs["prev_action"] = np.asarray(prev_action, np.float32)
        obs["goal"] = goal_in_body(world).astype(np.float32)
        return obs


def checked_goals(goals: Any, arena_half_m: float) -> np.ndarray:
    """Goals as a (k, 2) float array, refused with the reason when empty, not 2-d points, or off the arena."""
    arr = np.asarray(goals, dtype=float)
    if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] != 2:
        raise ConfigError(f"reset option 'goals' must be a non-empty list of [x, y] points, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)) or np.abs(arr).max() > arena_half_m:
        raise ConfigError(
            f"reset option 'goals' must lie inside the arena (|x|, |y| <= {arena_half_m:g} m), got {arr.tolist()}"
        )
    return arr


class PlannerEnv(gym.Env):
    """The planner environment on one scene; `terrain_cost` plugs in r_terrain (None: 0).

    `scene` overrides the preset named in the config with a hand-made spec (tests, custom layouts);
    ``reset(options={"goal_index": k})`` then is not available. `normalize_actions` switches the action space
    from the physical Box [-max_delta, max_delta] (default) to [-1, 1]^3 (see the module docstring;
    `physical_action_space` is the physical one in both cases, `to_command_change` the mapping).
    `render_mode` is one of `RENDER_MODES` or None; `chase_view` sets the ``rgb_array_chase`` view and
    `topdown_size_px` the side of the ``rgb_array_topdown`` map.
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": list(RENDER_MODES), "render_fps": PLANNER_HZ}

    def __init__(
        self,
        config: PlannerEnvConfig = PlannerEnvConfig(),
        *,
        depth_encoder: FrameEncoder | None = None,
        rgb_encoder: FrameEncoder | None = None,
        terrain_cost: TerrainCost | None = None,
        render_mode: str | None = None,
        scene: SceneSpec | None = None,
        normalize_actions: bool = False,
        chase_view: ChaseViewConfig | None = None,
        topdown_size_px: int = 256,
    ) -> None:
        if render_mode is not None and render_mode not in RENDER_MODES:
            raise ConfigError(f"render_mode {render_mode!r} unknown; choose one of {RENDER_MODES} or None")
        self.config = config
        self.scene: SceneSpec = scene or generate_scene(config.scene, config.seed, config.goal_index)
        self.world = World(self.scene, camera=config.camera)
        self.terrain_cost = terrain_cost
        self.render_mode = render_mode
        self.obs_builder = ObservationBuilder(config, depth_encoder, rgb_encoder)
        self.observation_space = self.obs_builder.space
        delta = np.asarray(config.max_delta, dtype=np.float32)
        self.physical_action_space = gym.spaces.Box(-delta, delta, (3,), np.float32)
        """Command change per step (vx m/s, vy m/s, yaw rate rad/s), whichever scale `action_space` has."""
        self.normalize_actions = bool(normalize_actions)
        self.action_space = (
            gym.spaces.Box(-1.0, 1.0, (3,), np.float32) if self.normalize_actions else self.physical_action_space
        )
        self.command = np.zeros(3)
        self.prev_action = np.zeros(3)
        self._max_steps = round(config.episode_s / (config.control_per_step * self.world.control_dt_s))
        self._steps = 0
        self._frame: RGBDFrame | None = None
        self._trail: list[np.ndarray] = []
        self._chase = (
            ChaseCamera(self.world.model, chase_view or ChaseViewConfig()) if render_mode == "rgb_array_chase" else None
        )
        self._topdown_size_px = topdown_size_px
        self._topdown = TopDownMap(self.scene, topdown_size_px) if render_mode == "rgb_array_topdown" else None

    def to_command_change(self, action: np.ndarray) -> np.ndarray:
        """The command change (3,) float64, physical units, that `action` (in `action_space`) asks for, clipped
        to the bounds: low + (a + 1) / 2 * (high - low) for a normalised action a, else the action itself."""
        bound = np.asarray(self.config.max_delta, dtype=float)
        a = np.asarray(action, dtype=float)
        if self.normalize_actions:
            a = -bound + (np.clip(a, -1.0, 1.0) + 1.0) / 2.0 * (2.0 * bound)
        return np.clip(a, -bound, bound)

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Restart at the scene's start pose.

        ``options={"goal_index": k}`` switches to the preset scene's k-th goal sequence; ``options={"goals":
        [[x, y], ...]}`` sets the goals (world frame, metres, visited in order) for this and later episodes.
        """
        super().reset(seed=seed)
        if seed is not None and self.world.camera is not None:
            self.world.camera.reseed(seed)  # Gymnasium's contract: a seeded reset repeats the episode, noise included
        options = options or {}
        if "goal_index" in options and "goals" in options:
            raise ConfigError("reset options: give either 'goal_index' or 'goals', not both")
        if "goal_index" in options:
            if self.scene.name != self.config.scene:
                raise ConfigError("goal_index options need a preset scene; this env was given a custom SceneSpec")
            self.scene = generate_scene(self.config.scene, self.config.seed, int(options["goal_index"]))
            self.world.scene = self.scene
            self.world.goals = np.asarray(self.scene.goals, dtype=float)
        if "goals" in options:
            self.world.goals = checked_goals(options["goals"], self.scene.arena_half_m)
        truth = self.world.reset()
        self.command = np.zeros(3)
        self.prev_action = np.zeros(3)
        self._steps = 0
        self._trail = [self.world.base_xy()]
        self._frame = self.world.render()
        self.obs_builder.reset(self._frame)
        info = {**truth.to_info(), "command": self.command.copy(), "goal_xy": self.world.goal_xy}
        return self.obs_builder.build(self.world, self.prev_action), info

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        reward, terminated, truncated, info = self.advance(self.command + self.to_command_change(action))
        self._frame = self.world.render()
        self.obs_builder.push(self._frame)
        obs = self.obs_builder.build(self.world, self.prev_action)
        return obs, reward, terminated, truncated, info

    def advance(
        self,
        command: np.ndarray,
        *,
        on_control: Callable[[StepTruth], None] | None = None,
        on_physics: Callable[[], None] | None = None,
    ) -> tuple[float, bool, bool, dict[str, Any]]:
        """One planner step tracking the absolute `command` (clamped to the controller's bounds); no frame is
        rendered. Returns (reward, terminated, truncated, info) as `step` does.

        `step` calls it with the previous command plus the clamped action; the recorder calls it with a
        demonstrator's command. `on_control(truth)` runs after every 20 ms control period and `on_physics`
        after every physics tick (the recorder's 50 Hz and 200 Hz / camera samplers).
        """
        cfg = self.config
        command = np.clip(np.asarray(command, dtype=float), COMMAND_LOW, COMMAND_HIGH)
        applied = command - self.command
        world = self.world
        x0, yaw0 = world.base_xy(), world.base_yaw()
        goal0 = world.goal_xy
        t0 = world.time_s
        cost = float(self.terrain_cost(world, command)) if self.terrain_cost is not None else 0.0
        collided = arrived = False
        truth: StepTruth | None = None
        for _ in range(cfg.control_per_step):
            truth = world.step(command, on_physics_step=on_physics)
            collided |= truth.collided
            arrived |= truth.arrived
            if on_control is not None:
                on_control(truth)
            if truth.fallen:
                break
        assert truth is not None
        dt = world.time_s - t0
        x1 = world.base_xy()
        terms = {
            k: float(v[0])
            for k, v in step_terms(
                x0[None], x1[None], yaw0, world.base_yaw(), goal0[None], dt, arrived, cost, collided,
                cfg.weights.arrive_bonus,
            ).items()
        }
        reward = float(combine(terms, cfg.weights))
        info: dict[str, Any] = {
            **truth.to_info(),
            "x": x0,
            "goal_xy": goal0,
            "to_goal": goal0 - x0,
            "v_xy": (x1 - x0) / dt,
            "v_x": terms["fov"],
            "collided_any": collided,
            "arrived_any": arrived,
            "command": command.copy(),
            "action": applied.copy(),
            "dt_s": dt,
            "reward_terms": terms,
            "terrain_cost": cost,
        }
        self.command = command
        self.prev_action = applied
        self._trail.append(x1)
        self._steps += 1
        terminated = bool(world.done or truth.fallen)
        truncated = bool(not terminated and self._steps >= self._max_steps)
        return reward, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        """The view `render_mode` names (see the module docstring) of the current state; None before the first
        reset, and None with a warning when the env was made without a render mode."""
        if self.render_mode is None:
            gym.logger.warn(
                "PlannerEnv.render() was called without a render_mode; make the env with one of "
                f"{RENDER_MODES}, e.g. gymnasium.make('travdata/Planner-v0', render_mode='rgb_array')"
            )
            return None
        if self._frame is None:
            return None
        if self.render_mode == "rgb_array":
            return self._frame.rgb.copy()
        if self.render_mode == "depth_array":
            return self._frame.depth_m.copy()
        world = self.world
        if self.render_mode == "rgb_array_chase":
            assert self._chase is not None
            return self._chase.render(world.data, world.base_position(), world.base_yaw())
        if self._topdown is None or self._topdown.scene is not self.scene:  # reset chose another goal sequence
            self._topdown = TopDownMap(self.scene, self._topdown_size_px)
        trail = np.array(self._trail)
        return self._topdown.frame(world.base_xy(), world.base_yaw(), world.goals, world.goal_index, trail)

    def close(self) -> None:
        """Free the camera's GL context, if any; safe to call twice."""
        if self.world.camera is not None:
            self.world.camera.close()


def make_planner_env(
    scene: str | SceneSpec | None = None,
    *,
    config: PlannerEnvConfig | None = None,
    normalize_actions: bool = True,
    render_mode: str | None = None,
    depth_encoder: FrameEncoder | None = None,
    rgb_encoder: FrameEncoder | None = None,
    terrain_cost: TerrainCost | None = None,
    chase_view: ChaseViewConfig | None = None,
    topdown_size_px: int = 256,
    **config_fields: Any,
) -> PlannerEnv:
    """The ``travdata/Planner-v0`` entry point: a `PlannerEnv` with normalised actions by default.

    `scene` is a preset name (``train``, ``sparse``, ``dense``, ``unseen``) or a `SceneSpec`; None keeps the
    config's (default ``train``). `config_fields` override fields of `config` (default `PlannerEnvConfig()`),
    e.g. ``n_rgb=0`` or ``camera=CameraConfig(width=32, height=24)``; ``seed`` there is the scene layout seed,
    ``reset(seed=...)`` the episode's.
    """
    base = config or PlannerEnvConfig()
    known = {f.name for f in dataclasses.fields(PlannerEnvConfig)}
    unknown = sorted(set(config_fields) - known)
    if unknown:
        raise ConfigError(
            f"travdata/Planner-v0 got unknown option(s) {unknown}; PlannerEnvConfig fields are {sorted(known)}"
        )
    spec = scene if isinstance(scene, SceneSpec) else None
    if isinstance(scene, str):
        config_fields["scene"] = scene
    return PlannerEnv(
        dataclasses.replace(base, **config_fields),
        depth_encoder=depth_encoder,
        rgb_encoder=rgb_encoder,
        terrain_cost=terrain_cost,
        render_mode=render_mode,
        scene=spec,
        normalize_actions=normalize_actions,
        chase_view=chase_view,
        topdown_size_px=topdown_size_px,
    )


make_planner_env.metadata = PlannerEnv.metadata  # type: ignore[attr-defined]  # gymnasium.make reads the modes

__all__ = [
    "PLANNER_HZ",
    "RENDER_MODES",
    "STAGE2_WEIGHTS",
    "FrameEncoder",
    "ObservationBuilder",
    "PlannerEnv",
    "PlannerEnvConfig",
    "RewardWeights",
    "TerrainCost",
    "goal_in_body",
    "make_planner_env",
    "pool_oracle_cost",
]
