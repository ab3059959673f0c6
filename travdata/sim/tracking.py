"""Velocity-tracking measurements of the trot controller on flat ground of a given friction.

Each trial holds one command for a few seconds on a plane of one friction and measures, after a settling
time, the RMSE of the body-frame planar velocity (instantaneous, sampled at 50 Hz) against the command, the
yaw-rate RMSE, base shaking (RMS roll/pitch rate), foot slip (mean horizontal speed of feet in contact) and
whether the robot fell. `travdata sim track`, the tests and bench/locomotion.py all use it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from travdata.sim import robot as R
from travdata.sim.controller import TrotConfig, TrotController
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
    """Hold `command` for `seconds` on a plane of sliding friction `friction` and measure the tracking."""
    model = mujoco.MjModel.from_xml_string(R.robot_mjcf(floor_friction=friction))
    data = mujoco.MjData(model)
    R.reset_to_stand(model, data)
    ctrl = TrotController(model, trot)
    ctrl.reset(data)
    state = RobotState(model)
    cmd = np.asarray(command, dtype=np.float64)
    n = round(seconds / ctrl.control_dt_s)
    first = round(settle_s / ctrl.control_dt_s)
    lin, yaw, shake, slip = [], [], [], []
    prev_contact, _ = state.foot_contacts(data)
    prev_feet = data.geom_xpos[state.feet, :2].copy()
    fell = False
    for k in range(n):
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
                slip.append(
                    float(np.linalg.norm(feet[both] - prev_feet[both], axis=1).mean() / ctrl.control_dt_s)
                )
        prev_contact, prev_feet = contact, feet
        if data.xpos[state.trunk][2] < FALL_HEIGHT_M:
            fell = True
            break
    return TrackingResult(
        command=(float(cmd[0]), float(cmd[1]), float(cmd[2])),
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
        from travdata.errors import ConfigError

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


__all__ = [
    "DEFAULT_COMMANDS",
    "TrackingResult",
    "TrackingSummary",
    "summarise",
    "track_command",
    "tracking_report",
]
