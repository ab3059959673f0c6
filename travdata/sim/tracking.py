"""Velocity-tracking measurements of the trot controller on flat ground of a given friction.

Each trial holds one command for a few seconds on a plane of one friction and measures, after a settling
time, the RMSE of the body-frame planar velocity (instantaneous, sampled at 50 Hz) against the command, the
yaw-rate RMSE, base shaking (RMS roll/pitch rate), foot slip (mean horizontal speed of feet in contact) and
whether the robot fell. A second kind of trial follows a planner-like random walk of commands (a bounded
change every 0.2 s), which is how the navigation stack drives the robot: on slippery ground most of the
degradation shows up while the robot accelerates and turns, less in steady straight trotting.
`travdata sim track`, the tests and bench/locomotion.py all use it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from travdata.errors import ConfigError
from travdata.sim import robot as R
from travdata.sim.controller import COMMAND_HIGH, COMMAND_LOW, TrotConfig, TrotController
from travdata.sim.critic_input import RobotState
from travdata.sim.rollout import FALL_HEIGHT_M

DEFAULT_COMMANDS: tuple[tuple[float, float, float], ...] = (
    (0.0, 0.0, 0.0),
    (0.3, 0.0, 0.0),
    (0.6, 0.0, 0.0),
    (0.8, 0.0, 0.0),
    (-0.3, 0.0, 0.0),
    (0.0, 0.3, 0.0),
    (0.0, -0.3, 0.0),
    (0.0, 0.0, 1.0),
    (0.0, 0.0, -1.0),
    (0.5, 0.2, 0.5),
    (0.5, -0.2, -0.5),
    (0.8, 0.0, 0.5),
)
"""Commands (vx, vy, yaw rate) spread over the controller's range, used by the tracking report."""


@dataclass(frozen=True)
class TrackingResult:
    """One command held on one friction."""

    command: tuple[float, float, float]
    friction: float
    lin_rmse_m_s: float
    """RMSE of the body-frame (vx, vy) against the command after settling."""
    yaw_rmse_rad_s: float
    """RMSE of the yaw rate against the command."""
    shake_rad_s: float
    """RMS roll/pitch rate of the trunk."""
    slip_m_s: float
    """Mean horizontal speed of feet in contact."""
    fell: bool

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return asdict(self)


def track_command(
    command: Sequence[float],
    friction: float = 1.0,
    *,
    seconds: float = 4.0,
    settle_s: float = 1.0,
    trot: TrotConfig | None = None,
) -> TrackingResult:
    """Hold `command` for `seconds` on a plane of sliding friction `friction` and measure the tracking.

    The robot starts standing, so the trial includes accelerating to the command within `settle_s` and after.
    """
    cmd = np.asarray(command, dtype=np.float64)
    schedule = np.repeat(cmd[None], round(seconds / 0.02), axis=0)
    return _track(schedule, friction, settle_s=settle_s, trot=trot, label=(float(cmd[0]), float(cmd[1]), float(cmd[2])))


RANDOM_WALK_STEP = (0.1, 0.06, 0.2)
"""Largest change of (vx, vy, yaw rate) per planner step in `track_random_walk`."""


def random_walk_commands(seconds: float, seed: int, *, planner_hz: float = 5.0) -> np.ndarray:
    """A planner-like command schedule (N, 3) at 50 Hz: from (0.4, 0, 0), a bounded random step every
    1 / `planner_hz` s, clamped to the controller's range."""
    rng = np.random.default_rng(seed)
    n = round(seconds / 0.02)
    hold = max(1, round(50.0 / planner_hz))
    step = np.asarray(RANDOM_WALK_STEP)
    cmd = np.array([0.4, 0.0, 0.0])
    out = np.empty((n, 3))
    for k in range(n):
        if k % hold == 0 and k > 0:
            cmd = np.clip(cmd + rng.uniform(-step, step), COMMAND_LOW, COMMAND_HIGH)
        out[k] = cmd
    return out


def track_random_walk(
    friction: float = 1.0, *, seconds: float = 15.0, seed: int = 0, settle_s: float = 2.0
) -> TrackingResult:
    """Follow `random_walk_commands` (as a 5 Hz planner would drive the robot) and measure the tracking.

    The result's `command` is (nan, nan, nan): there is no single command.
    """
    schedule = random_walk_commands(seconds, seed)
    return _track(schedule, friction, settle_s=settle_s, trot=None, label=(float("nan"),) * 3)


def _track(
    schedule: np.ndarray,
    friction: float,
    *,
    settle_s: float,
    trot: TrotConfig | None,
    label: tuple[float, float, float],
) -> TrackingResult:
    model = mujoco.MjModel.from_xml_string(R.robot_mjcf(floor_friction=friction))
    data = mujoco.MjData(model)
    R.reset_to_stand(model, data)
    ctrl = TrotController(model, trot)
    ctrl.reset(data)
    state = RobotState(model)
    first = round(settle_s / ctrl.control_dt_s)
    lin, yaw, shake, slip = [], [], [], []
    prev_contact, _ = state.foot_contacts(data)
    prev_feet = data.geom_xpos[state.feet, :2].copy()
    fell = False
    for k, cmd in enumerate(schedule):
        ctrl.step(data, cmd)
        v = state.body_velocity(data)
        w = state.body_angular_velocity(data)
        contact, _ = state.foot_contacts(data)
        feet = data.geom_xpos[state.feet, :2].copy()
        if k >= first:
            lin.append(float(np.sum((v[:2] - ctrl.command[:2]) ** 2)))
            yaw.append(float((w[2] - ctrl.command[2]) ** 2))
            shake.append(float(np.sum(w[:2] ** 2)))
            both = contact & prev_contact
            if both.any():
                slip.append(float(np.linalg.norm(feet[both] - prev_feet[both], axis=1).mean() / ctrl.control_dt_s))
        prev_contact, prev_feet = contact, feet
        if data.xpos[state.trunk][2] < FALL_HEIGHT_M:
            fell = True
            break
    return TrackingResult(
        command=label,
        friction=float(friction),
        lin_rmse_m_s=float(np.sqrt(np.mean(lin))) if lin else float("nan"),
        yaw_rmse_rad_s=float(np.sqrt(np.mean(yaw))) if yaw else float("nan"),
        shake_rad_s=float(np.sqrt(np.mean(shake))) if shake else float("nan"),
        slip_m_s=float(np.mean(slip)) if slip else float("nan"),
        fell=fell,
    )


@dataclass(frozen=True)
class TrackingSummary:
    """Aggregate over commands at one friction."""

    friction: float
    n_commands: int
    lin_rmse_m_s: float
    """RMSE pooled over all commands (root of the mean of per-command mean squared errors)."""
    worst_lin_rmse_m_s: float
    yaw_rmse_rad_s: float
    shake_rad_s: float
    slip_m_s: float
    falls: int

    def to_dict(self) -> dict:
        """JSON-ready form."""
        return asdict(self)


def summarise(results: Sequence[TrackingResult]) -> TrackingSummary:
    """Pool per-command results that share one friction."""
    frictions = {r.friction for r in results}
    if len(frictions) != 1:
        raise ConfigError(f"summarise needs results at one friction, got {sorted(frictions)}")
    return TrackingSummary(
        friction=results[0].friction,
        n_commands=len(results),
        lin_rmse_m_s=float(np.sqrt(np.mean([r.lin_rmse_m_s**2 for r in results]))),
        worst_lin_rmse_m_s=float(max(r.lin_rmse_m_s for r in results)),
        yaw_rmse_rad_s=float(np.sqrt(np.mean([r.yaw_rmse_rad_s**2 for r in results]))),
        shake_rad_s=float(np.sqrt(np.mean([r.shake_rad_s**2 for r in results]))),
        slip_m_s=float(np.nanmean([r.slip_m_s for r in results])),
        falls=sum(r.fell for r in results),
    )


def tracking_report(
    commands: Sequence[Sequence[float]] = DEFAULT_COMMANDS,
    frictions: Sequence[float] = (1.0, 0.15),
    *,
    seconds: float = 4.0,
) -> dict[float, tuple[TrackingSummary, list[TrackingResult]]]:
    """Friction -> (summary, per-command results) for every command at every friction."""
    out: dict[float, tuple[TrackingSummary, list[TrackingResult]]] = {}
    for mu in frictions:
        results = [track_command(c, mu, seconds=seconds) for c in commands]
        out[float(mu)] = (summarise(results), results)
    return out


def random_walk_report(
    frictions: Sequence[float] = (1.0, 0.15), *, seeds: Sequence[int] = (0, 1, 2), seconds: float = 15.0
) -> dict[float, tuple[TrackingSummary, list[TrackingResult]]]:
    """Friction -> (summary, per-seed results) of `track_random_walk` trials."""
    out: dict[float, tuple[TrackingSummary, list[TrackingResult]]] = {}
    for mu in frictions:
        results = [track_random_walk(mu, seconds=seconds, seed=s) for s in seeds]
        out[float(mu)] = (summarise(results), results)
    return out


__all__ = [
    "DEFAULT_COMMANDS",
    "RANDOM_WALK_STEP",
    "TrackingResult",
    "TrackingSummary",
    "random_walk_commands",
    "random_walk_report",
    "summarise",
    "track_command",
    "track_random_walk",
    "tracking_report",
]
