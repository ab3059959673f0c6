"""The paper's uncertainty experiment (Sec. VI): the estimator's sigma under one large disturbance vs nominal walking.

`disturbance_experiment` walks the simulated robot twice with the same seed, the same held command and the same
ground: once undisturbed (nominal) and once with one large disturbance at a known time, a lateral push (a planar
velocity kick added to the trunk, as the fit's push rollouts do, but larger) and/or a sudden friction drop held
for a while. Every control step it records the critic's feature columns and the measured body velocity, exactly
what a converted log holds, and runs the estimator on them (MC-dropout V_terrain, V_flat, T_track: the same
`Estimator.estimate` relabelling uses). The series are read at `rate_hz` (the planner's 5 Hz by default).

The rise ratio of a run is the peak sigma in the `window_s` after the disturbance divided by the mean sigma
before it (after the first `settle_s`, while the robot stands up); the nominal run's ratio over the same window
says how much of that a window's peak gives on its own (gait-cycle ripple, MC sampling noise), so compare the
two, not the disturbed ratio with 1.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import asdict, dataclass
from pathlib import Path

import mujoco
import numpy as np

from travdata.errors import ConfigError, EstimatorError
from travdata.io import features as F
from travdata.label.estimator_file import load_estimator
from travdata.label.estimators import make_estimator
from travdata.sim import robot as R
from travdata.sim.controller import TrotController
from travdata.sim.critic_input import RobotState, stack_features
from travdata.sim.rollout import FALL_HEIGHT_M, FALL_TILT_COS

SERIES = ("sigma", "cost", "v_terrain")
"""The per-frame estimator outputs each run keeps: sigma of V_terrain, T, mean V_terrain."""


@dataclass(frozen=True)
class DisturbanceConfig:
    """One disturbance experiment: what the robot does, what hits it and when, how sigma is read."""

    seconds: float = 10.0
    """Simulated seconds of each run."""
    disturb_at_s: float = 5.0
    """When the disturbance happens (s since the start); the robot stands up and trots before it."""
    push_speed_m_s: float = 1.5
    """Planar velocity kick added to the trunk at `disturb_at_s` (m/s); 0 for no push. The fit's push rollouts
    use 0.8."""
    push_direction_deg: float = 90.0
    """Direction of the kick in the robot's body frame (0 = forward, 90 = to its left: a lateral push)."""
    friction_drop: float | None = None
    """Ground friction from `disturb_at_s` for `friction_drop_s` seconds (None: no drop)."""
    friction_drop_s: float = 1.0
    """How long the friction drop lasts before the ground returns to `friction`."""
    friction: float = 0.8
    """Ground friction of both runs otherwise (grass-like: the fit's terrain set draws grass in 0.6-1.0)."""
    command: tuple[float, float, float] = (0.5, 0.0, 0.0)
    """The nominal command held throughout (vx m/s, vy m/s, yaw rate rad/s)."""
    window_s: float = 2.0
    """The window after the disturbance in which the peak sigma is read."""
    settle_s: float = 1.0
    """The baseline (mean sigma before the disturbance) leaves out the first seconds, while the robot stands up."""
    rate_hz: float = 50.0
    """Rate the series are read at: the control rate (50 Hz) keeps every step; the planner's 5 Hz sees 2-3 frames
    of a push's response, which lasts about 0.4 s, and often misses its peak."""
    inference: str | None = None
    """MC-dropout inference mode (None: the estimator file's)."""
    passes: int | None = None
    """Dropout passes n (None: the file's)."""
    seed: int = 0
    """Seeds the start heading and gait phase (both runs) and the dropout masks."""

    def __post_init__(self) -> None:
        if not self.seconds > 0 or not 0 < self.disturb_at_s < self.seconds:
            raise ConfigError(
                f"the disturbance at {self.disturb_at_s:g} s must fall inside the run of {self.seconds:g} s "
                "(0 < --at < --seconds)"
            )
        if self.push_speed_m_s < 0:
            raise ConfigError(f"push speed must be >= 0 m/s, got {self.push_speed_m_s:g}")
        if self.friction_drop is not None and not self.friction_drop > 0:
            raise ConfigError(f"friction drop must be > 0 (MuJoCo friction), got {self.friction_drop:g}")
        if self.push_speed_m_s == 0 and self.friction_drop is None:
            raise ConfigError("nothing disturbs the robot: give a push speed > 0 or a friction drop")
        if not self.friction > 0 or not self.friction_drop_s > 0 or not self.window_s > 0:
            raise ConfigError("friction, friction drop duration and window must be > 0")
        if not self.rate_hz > 0:
            raise ConfigError(f"rate must be > 0 Hz, got {self.rate_hz:g}")
        if not 0 <= self.settle_s < self.disturb_at_s:
            raise ConfigError(
                f"settle time {self.settle_s:g} s must lie in [0, {self.disturb_at_s:g}) (before the disturbance)"
            )
        if self.disturb_at_s + self.window_s > self.seconds + 1e-9:
            raise ConfigError(
                f"the {self.window_s:g} s window after the disturbance at {self.disturb_at_s:g} s runs past the "
                f"end of the {self.seconds:g} s run; lengthen the run or shorten the window"
            )


@dataclass(frozen=True)
class RunSeries:
    """One run's series at the read rate, float64 (M,) each."""

    sigma: np.ndarray
    """Standard deviation of V_terrain over the dropout passes."""
    cost: np.ndarray
    """T."""
    v_terrain: np.ndarray
    """Mean V_terrain over the passes."""
    fell_at_s: float | None
    """First time the trunk dropped below the fall height or tilted past 60 degrees (None: it did not)."""

    def rise_ratio(self, time_s: np.ndarray, at_s: float, window_s: float, settle_s: float = 0.0) -> float:
        """Peak sigma in [at_s, at_s + window_s) over the mean sigma in [settle_s, at_s)."""
        before = self.sigma[(time_s >= settle_s) & (time_s < at_s)]
        window = self.sigma[(time_s >= at_s) & (time_s < at_s + window_s)]
        return float(window.max() / max(float(before.mean()), 1e-12))

    def mean_ratio(self, time_s: np.ndarray, at_s: float, window_s: float, settle_s: float = 0.0) -> float:
        """Mean sigma in the window over the mean sigma in [settle_s, at_s) (less sensitive to one noisy frame)."""
        before = self.sigma[(time_s >= settle_s) & (time_s < at_s)]
        window = self.sigma[(time_s >= at_s) & (time_s < at_s + window_s)]
        return float(window.mean() / max(float(before.mean()), 1e-12))


@dataclass(frozen=True)
class DisturbanceResult:
    """Both runs' series on one time axis, and their rise ratios."""

    time_s: np.ndarray
    """(M,) time of each read frame since the start (s)."""
    nominal: RunSeries
    disturbed: RunSeries
    rise_ratio: float
    """Disturbed run: peak sigma in the window after the disturbance / mean sigma before it."""
    nominal_rise_ratio: float
    """The same ratio for the nominal run over the same window."""
    mean_ratio: float
    """Disturbed run: mean sigma in the window / mean before."""
    nominal_mean_ratio: float
    config: DisturbanceConfig
    estimator: str
    """The estimator's resolved path."""
    estimator_sha256: str

    def to_dict(self) -> dict:
        """JSON-ready: the config, the ratios and both series."""
        out = {
            "config": asdict(self.config),
            "estimator": self.estimator,
            "estimator_sha256": self.estimator_sha256,
            "rise_ratio": self.rise_ratio,
            "nominal_rise_ratio": self.nominal_rise_ratio,
            "mean_ratio": self.mean_ratio,
            "nominal_mean_ratio": self.nominal_mean_ratio,
            "time_s": self.time_s.tolist(),
        }
        for name, run in (("nominal", self.nominal), ("disturbed", self.disturbed)):
            out[name] = {key: getattr(run, key).tolist() for key in SERIES} | {"fell_at_s": run.fell_at_s}
        return out


def disturbance_experiment(
    config: DisturbanceConfig, estimator: str | Path = "builtin", out_png: str | Path | None = None
) -> DisturbanceResult:
    """Run the nominal and the disturbed walk, estimate sigma on both, and write the PNG and JSON when asked.

    `out_png` gets the figure (sigma over time, both runs, the disturbance marked); its `.json` sibling gets
    `DisturbanceResult.to_dict()`. Both are written to a temporary name and renamed into place.
    """
    loaded = load_estimator(estimator)
    if loaded.estimator.method != "value":
        raise EstimatorError(
            f"estimator {loaded.path} is a '{loaded.estimator.method}' estimator, which has no sigma; "
            "pass a value estimator (e.g. builtin)"
        )
    est = make_estimator(loaded.estimator, config.inference, config.passes, config.seed)
    nominal = _run(config, est, disturbed=False)
    disturbed = _run(config, est, disturbed=True)
    time_s = nominal[0]
    at, win = config.disturb_at_s, config.window_s
    ratio = {"at_s": at, "window_s": win, "settle_s": config.settle_s}
    result = DisturbanceResult(
        time_s=time_s,
        nominal=nominal[1],
        disturbed=disturbed[1],
        rise_ratio=disturbed[1].rise_ratio(time_s, **ratio),
        nominal_rise_ratio=nominal[1].rise_ratio(time_s, **ratio),
        mean_ratio=disturbed[1].mean_ratio(time_s, **ratio),
        nominal_mean_ratio=nominal[1].mean_ratio(time_s, **ratio),
        config=config,
        estimator=str(loaded.path),
        estimator_sha256=loaded.sha256,
    )
    if out_png is not None:
        out_png = Path(out_png)
        _write_png(result, out_png)
        _write_text(json_path(out_png), json.dumps(result.to_dict(), indent=1, allow_nan=False) + "\n")
    return result


def json_path(out_png: str | Path) -> Path:
    """Where `disturbance_experiment` writes the JSON beside the PNG `out_png`."""
    return Path(out_png).with_suffix(".json")


def _run(config: DisturbanceConfig, est, disturbed: bool) -> tuple[np.ndarray, RunSeries]:
    """Simulate one run at the control rate, estimate every frame, and read the series at `config.rate_hz`."""
    rng = np.random.default_rng(config.seed)
    yaw, phase = float(rng.uniform(-np.pi, np.pi)), float(rng.random())
    model = mujoco.MjModel.from_xml_string(R.robot_mjcf())
    data = mujoco.MjData(model)
    floor = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "floor")
    state = RobotState(model)
    controller = TrotController(model)
    dt = controller.control_dt_s
    n_steps = round(config.seconds / dt)
    at_step = round(config.disturb_at_s / dt)
    drop_end = at_step + max(1, round(config.friction_drop_s / dt))
    model.geom_friction[floor, 0] = config.friction
    R.reset_to_stand(model, data, yaw_rad=yaw)
    controller.reset(data, phase=phase)
    command = np.asarray(config.command, dtype=np.float64)
    frames, velocity, fell_at = [], [], None
    for k in range(n_steps):
        if disturbed and config.friction_drop is not None:
            model.geom_friction[floor, 0] = config.friction_drop if at_step <= k < drop_end else config.friction
        if disturbed and k == at_step and config.push_speed_m_s > 0:
            _push(data, state, config.push_speed_m_s, math.radians(config.push_direction_deg))
        # the frame is observed before acting, as the rollouts and a log's synchronised frame see it
        frames.append(state.state_features(data, command, controller.joint_targets, controller.gait_phase))
        v, w = state.body_velocity(data), state.body_angular_velocity(data)
        velocity.append([v[0], v[1], w[2]])
        controller.step(data, command)
        g = state.projected_gravity(data)
        if fell_at is None and (data.xpos[state.trunk][2] < FALL_HEIGHT_M or -g[2] < FALL_TILT_COS):
            fell_at = (k + 1) * dt
    columns = stack_features(frames)
    columns[F.VELOCITY] = np.asarray(velocity)
    episode = np.zeros(n_steps, dtype=np.int64)
    trav = est.estimate(columns, episode, 1.0 / dt)
    time_s = np.arange(n_steps) * dt
    keep = _read_steps(n_steps, dt, config.rate_hz)
    return time_s[keep], RunSeries(
        sigma=trav.sigma[keep],
        cost=trav.cost[keep],
        v_terrain=np.asarray(trav.extra["v_terrain"])[keep],
        fell_at_s=fell_at,
    )


def _push(data: mujoco.MjData, state: RobotState, speed_m_s: float, direction_rad: float) -> None:
    """Add a planar velocity kick to the trunk, `direction_rad` from the robot's heading (world-frame qvel)."""
    rot = data.xmat[state.trunk].reshape(3, 3)
    heading = math.atan2(rot[1, 0], rot[0, 0])
    angle = heading + direction_rad
    data.qvel[state.base_dof : state.base_dof + 2] += speed_m_s * np.array([math.cos(angle), math.sin(angle)])


def _read_steps(n_steps: int, dt: float, rate_hz: float) -> np.ndarray:
    """Indices of the control steps read at `rate_hz` (every step when the rate is the control rate or above)."""
    stride = max(1, round(1.0 / (rate_hz * dt)))
    return np.arange(0, n_steps, stride)


def _write_png(result: DisturbanceResult, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cfg = result.config
    what = []
    if cfg.push_speed_m_s > 0:
        what.append(f"push {cfg.push_speed_m_s:g} m/s at {cfg.push_direction_deg:g} deg")
    if cfg.friction_drop is not None:
        what.append(f"friction {cfg.friction:g} -> {cfg.friction_drop:g} for {cfg.friction_drop_s:g} s")
    fig, ax = plt.subplots(figsize=(8, 3.5), dpi=120)
    # the nominal line goes on top, thinner: both runs share the seed, so they coincide before the disturbance
    label = "disturbed: " + ", ".join(what)
    ax.plot(result.time_s, result.disturbed.sigma, color="tab:orange", linewidth=2.0, label=label)
    ax.plot(result.time_s, result.nominal.sigma, color="tab:blue", linewidth=0.9, label="nominal walking (same seed)")
    ax.axvline(cfg.disturb_at_s, color="k", linestyle="--", linewidth=1)
    ax.axvspan(cfg.disturb_at_s, cfg.disturb_at_s + cfg.window_s, color="0.9", zorder=0)
    for run, colour in ((result.nominal, "tab:blue"), (result.disturbed, "tab:orange")):
        if run.fell_at_s is not None:
            ax.axvline(run.fell_at_s, color=colour, linestyle=":", linewidth=1)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("sigma of V_terrain")
    ax.set_title(
        f"rise ratio (peak in {cfg.window_s:g} s after / mean before): disturbed {result.rise_ratio:.2f}, "
        f"nominal {result.nominal_rise_ratio:.2f}",
        fontsize=9,
    )
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    tmp = out.with_name(f".{out.name}.partial-{os.getpid()}")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(tmp, format="png")
        tmp.replace(out)
    finally:
        plt.close(fig)
        tmp.unlink(missing_ok=True)


def _write_text(out: Path, text: str) -> None:
    tmp = out.with_name(f".{out.name}.partial-{os.getpid()}")
    try:
        tmp.write_text(text)
        tmp.replace(out)
    finally:
        tmp.unlink(missing_ok=True)


__all__ = ["DisturbanceConfig", "DisturbanceResult", "RunSeries", "disturbance_experiment", "json_path"]
