"""Seeded locomotion rollouts of the trot controller on flat ground of random friction (policy evaluation).

`collect_locomotion_rollouts` walks the robot alone on a plane: each episode draws a friction (from one of
several ranges, by default grass-like 0.6-1.0 or the scenes' pool range 0.05-0.1, optionally switching once
mid-episode), a fresh command every couple of seconds, and optional pushes. Every 50 Hz control step it
records, *before* acting, the critic's feature columns and 47-value input, and *after* the 20 ms of physics,
the locomotion reward, the measured body velocity, the friction under the feet and whether the robot fell. Use it to fit
V^c (`travdata.sim.critic`), or V_flat / V_terrain in the traversability estimator: set
``frictions=((1.0, 1.0),)`` for flat-ground-only data, and read returns from
`LocomotionRollouts.discounted_returns`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from travdata.errors import ConfigError
from travdata.sim import robot as R
from travdata.sim.controller import COMMAND_HIGH, COMMAND_LOW, TrotConfig, TrotController
from travdata.sim.critic_input import RobotState, default_spec, stack_features
from travdata.sim.locomotion_reward import TERMS, LocomotionRewardConfig, reward_terms, total_reward
from travdata.sim.scene_spec import POOL_FRICTION_RANGE

FALL_HEIGHT_M = 0.16
"""An episode terminates when the trunk drops below this height..."""
FALL_TILT_COS = 0.5
"""...or tilts more than 60 degrees (body z axis up component below this)."""


@dataclass(frozen=True)
class RolloutConfig:
    """What the rollouts randomise and for how long."""

    n_episodes: int = 8
    """Number of episodes."""
    episode_s: float = 8.0
    """Episode length in simulated seconds (time limit; an episode ends earlier if the robot falls)."""
    frictions: tuple[tuple[float, float], ...] = ((0.6, 1.0), POOL_FRICTION_RANGE)
    """Friction ranges; each episode picks one range uniformly, then a value uniformly inside it (default:
    grass-like, and the scenes' pools)."""
    friction_switch_prob: float = 0.3
    """Chance that an episode re-draws its friction once, at a uniformly random time."""
    command_hold_s: tuple[float, float] = (1.5, 3.0)
    """A new command is drawn after a hold time uniform in this range (s)."""
    zero_command_prob: float = 0.1
    """Chance that a drawn command is (0, 0, 0)."""
    command_low: tuple[float, float, float] = tuple(COMMAND_LOW)
    """Lower bounds of the uniformly drawn command (vx, vy, yaw rate)."""
    command_high: tuple[float, float, float] = tuple(COMMAND_HIGH)
    """Upper bounds of the uniformly drawn command."""
    push_prob_per_s: float = 0.0
    """Rate of random pushes (per second); a push adds a planar velocity kick to the trunk."""
    push_speed_m_s: float = 0.5
    """Magnitude of a push's velocity kick."""
    seed: int = 0
    """Seeds everything: frictions, commands, pushes, start phase and heading."""
    trot: TrotConfig = field(default_factory=TrotConfig)
    """Controller parameters."""
    reward: LocomotionRewardConfig = field(default_factory=LocomotionRewardConfig)
    """Reward weights."""

    def __post_init__(self) -> None:
        if self.n_episodes < 1 or self.episode_s <= 0:
            raise ConfigError(f"RolloutConfig needs n_episodes >= 1 and episode_s > 0, got {self}")
        for lo, hi in self.frictions:
            if not 0.0 < lo <= hi:
                raise ConfigError(f"RolloutConfig.frictions: range ({lo}, {hi}) must satisfy 0 < low <= high")


@dataclass(frozen=True)
class LocomotionRollouts:
    """Per-control-step records of all episodes, concatenated; N steps in total, all arrays row-aligned."""

    critic_obs: np.ndarray
    """(N, 47) float32 critic inputs, observed before acting."""
    columns: dict[str, np.ndarray]
    """The feature columns `critic_obs` was built from (names from travdata.io.features), (N, ...)."""
    reward: np.ndarray
    """(N,) locomotion reward earned over the step (weights already times dt)."""
    reward_terms: dict[str, np.ndarray]
    """Unweighted reward terms, (N,) each."""
    done: np.ndarray
    """(N,) bool, last step of an episode (fall or time limit)."""
    terminated: np.ndarray
    """(N,) bool, the episode ended because the robot fell (no bootstrapping past it)."""
    episode: np.ndarray
    """(N,) int episode index."""
    time_s: np.ndarray
    """(N,) time since the episode's start, at the start of the step."""
    command: np.ndarray
    """(N, 3) command (vx m/s, vy m/s, yaw rate rad/s)."""
    velocity: np.ndarray
    """(N, 3) measured body-frame (vx, vy, yaw rate) at the end of the step."""
    friction: np.ndarray
    """(N,) ground friction set for the step."""
    foot_friction: np.ndarray
    """(N,) mean friction of the contacts under the feet (the value MuJoCo uses); NaN in flight."""
    config: RolloutConfig

    @property
    def n_steps(self) -> int:
        """N."""
        return int(self.reward.shape[0])

    def discounted_returns(self, gamma: float = 0.99, values: np.ndarray | None = None) -> np.ndarray:
        """(N,) discounted returns of the rest of each episode.

        Time-limit ends bootstrap with `values` (N,) of the final step's value when given (else zero); falls
        never bootstrap.
        """
        out = np.zeros(self.n_steps)
        running = 0.0
        for i in range(self.n_steps - 1, -1, -1):
            if self.done[i]:
                running = 0.0 if (self.terminated[i] or values is None) else float(values[i])
            running = float(self.reward[i]) + gamma * running
            out[i] = running
        return out


def _draw_friction(rng: np.random.Generator, ranges: tuple[tuple[float, float], ...]) -> float:
    lo, hi = ranges[int(rng.integers(len(ranges)))]
    return float(rng.uniform(lo, hi))


def _draw_command(rng: np.random.Generator, cfg: RolloutConfig) -> np.ndarray:
    if rng.random() < cfg.zero_command_prob:
        return np.zeros(3)
    return rng.uniform(cfg.command_low, cfg.command_high)


def collect_locomotion_rollouts(config: RolloutConfig | None = None) -> LocomotionRollouts:
    """Run `config.n_episodes` seeded episodes of the trot controller and return every step's record.

    Cost: about 0.4 ms of CPU per 20 ms step (one core), i.e. ~50 simulated seconds per wall second.
    """
    cfg = config or RolloutConfig()
    rng = np.random.default_rng(cfg.seed)
    model = mujoco.MjModel.from_xml_string(R.robot_mjcf())
    data = mujoco.MjData(model)
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    state = RobotState(model)
    controller = TrotController(model, cfg.trot)
    dt = controller.control_dt_s
    n_steps = round(cfg.episode_s / dt)

    frames: list[dict[str, np.ndarray]] = []
    rec: dict[str, list] = {k: [] for k in ("done", "term", "ep", "t", "cmd", "vel", "fric", "foot")}
    terms_rec: dict[str, list] = {k: [] for k in TERMS}
    for episode in range(cfg.n_episodes):
        friction = _draw_friction(rng, cfg.frictions)
        switch_step = int(rng.integers(n_steps)) if rng.random() < cfg.friction_switch_prob else -1
        model.geom_friction[floor, 0] = friction
        R.reset_to_stand(model, data, yaw_rad=float(rng.uniform(-np.pi, np.pi)))
        controller.reset(data, phase=float(rng.random()))
        command = _draw_command(rng, cfg)
        next_command_step = round(rng.uniform(*cfg.command_hold_s) / dt)
        qd_prev = state.joint_velocity(data)
        for k in range(n_steps):
            if k == switch_step:
                friction = _draw_friction(rng, cfg.frictions)
                model.geom_friction[floor, 0] = friction
            if k == next_command_step:
                command = _draw_command(rng, cfg)
                next_command_step = k + round(rng.uniform(*cfg.command_hold_s) / dt)
            if cfg.push_prob_per_s > 0 and rng.random() < cfg.push_prob_per_s * dt:
                angle = rng.uniform(-np.pi, np.pi)
                data.qvel[state.base_dof : state.base_dof + 2] += cfg.push_speed_m_s * np.array(
                    [np.cos(angle), np.sin(angle)]
                )
            frames.append(state.state_features(data, command, controller.joint_targets, controller.gait_phase))
            controller.step(data, command)
            v = state.body_velocity(data)
            w = state.body_angular_velocity(data)
            g = state.projected_gravity(data)
            qd = state.joint_velocity(data)
            contact, foot_mu = state.foot_contacts(data)
            terms = reward_terms(
                velocity=v,
                angular_velocity=w,
                projected_gravity=g,
                command=controller.command,
                joint_velocity=qd,
                joint_acceleration=(qd - qd_prev) / dt,
                contact=contact,
                scheduled_stance=controller.in_stance,
                foot_velocity=state.foot_velocity_xy(data),
                config=cfg.reward,
            )
            qd_prev = qd
            for name in TERMS:
                terms_rec[name].append(float(terms[name]))
            fell = bool(data.xpos[state.trunk][2] < FALL_HEIGHT_M or -g[2] < FALL_TILT_COS)
            rec["term"].append(fell)
            rec["done"].append(fell or k == n_steps - 1)
            rec["ep"].append(episode)
            rec["t"].append(k * dt)
            rec["cmd"].append(controller.command.copy())
            rec["vel"].append(np.array([v[0], v[1], w[2]]))
            rec["fric"].append(friction)
            rec["foot"].append(float(np.nanmean(foot_mu)) if contact.any() else np.nan)
            if fell:
                break

    columns = stack_features(frames)
    terms_arr = {k: np.asarray(v) for k, v in terms_rec.items()}
    return LocomotionRollouts(
        critic_obs=default_spec().build(columns),
        columns=columns,
        reward=total_reward(terms_arr, cfg.reward),
        reward_terms=terms_arr,
        done=np.asarray(rec["done"], dtype=bool),
        terminated=np.asarray(rec["term"], dtype=bool),
        episode=np.asarray(rec["ep"], dtype=np.int64),
        time_s=np.asarray(rec["t"]),
        command=np.asarray(rec["cmd"]),
        velocity=np.asarray(rec["vel"]),
        friction=np.asarray(rec["fric"]),
        foot_friction=np.asarray(rec["foot"]),
        config=cfg,
    )


__all__ = [
    "FALL_HEIGHT_M",
    "FALL_TILT_COS",
    "LocomotionRollouts",
    "RolloutConfig",
    "collect_locomotion_rollouts",
]
