"""`travdata estimator fit`: Algorithm 1 of the paper on the simulated robot, written to an estimator file.

1. V_flat(g): rollouts of the trot controller on flat nominal ground, one command held per episode; a fresh
   MLP regresses the discounted return on the command (frames after the first `settle_s`, once the robot trots).
2. V_terrain(o|g): the critic V^c (shipped with the simulator, or brought from elsewhere: rsl_rl checkpoint,
   TorchScript, safetensors) with a dropout layer inserted right before its output layer, fine-tuned with the
   dropout on to fit returns on complex terrain (grass-like and pool-like friction, switches mid-episode).
3. Report: R^2 of both on held-out episodes, and how sigma grows on situations unlike the training data
   (pushes, and friction below anything seen in fitting), so the gains a, b can be judged.

Returns are discounted with the critic's gamma. Where an episode hits its time limit, the return is bootstrapped
with the steady-state value of its last second (mean reward / (1 - gamma)), not with V^c: the critic sees one
frame and averages grass and pool states that look alike, so its values on grass run low (measured 1.9 against
a Monte-Carlo return of 3.2), which would leak into both networks' targets.
b is set so that w1 = a - b sigma reaches 0 at `sigma_zero_factor` times the 95th percentile of sigma on
held-out training-like frames. This module lives in eval because it drives the simulator; the fitting itself
(`travdata.label.fit`) only knows arrays.

A critic trained elsewhere (`critic` a file, `input_spec` its input spec, e.g. the legged_gym-go1 preset) reads
its inputs built by that spec from the simulator's feature columns (`sim_columns`), so V_terrain is fine-tuned,
and V_flat and b are fitted, on the simulator's reward scale, as for the builtin critic. The file keeps the spec
unbound, so relabelling binds it to each dataset's own joint names.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace
from pathlib import Path

import mujoco
import numpy as np
import torch

from travdata.errors import ConfigError, EstimatorError
from travdata.io import features as F
from travdata.io.critic_obs import CriticInputSpec, previous_frame
from travdata.label.compose import Gains, TrackSpec
from travdata.label.critic_import import critic_from_state_dict, load_critic
from travdata.label.critic_spec import CriticSpecFile, bind_to_features, load_critic_spec
from travdata.label.estimator_file import EstimatorFile, check_cost_window, file_sha256
from travdata.label.estimators import sysid_signal
from travdata.label.fit import TrainConfig, fine_tune_v_terrain, fit_v_flat, r2_score, split_episodes
from travdata.label.mc_dropout import mc_dropout, plain_forward
from travdata.label.sysid import fit_sysid
from travdata.sim import robot as R
from travdata.sim.controller import TrotConfig
from travdata.sim.critic import CriticFitConfig, builtin_critic_path, critic_recipe, fit_critic
from travdata.sim.critic_input import RobotState, default_spec
from travdata.sim.rollout import RolloutConfig, collect_locomotion_rollouts
from travdata.sim.scene_spec import POOL_FRICTION_RANGE

CONTROL_HZ = 50.0
"""Rate of the rollouts' steps (the controller's)."""
LEGGED_GYM_ACTION_SCALE = 0.25
"""legged_gym's control.action_scale: joint target = 0.25 * action + default pose (rad)."""
SIM_FEATURES = "the simulator's feature columns"
"""How errors name the columns a foreign critic's input spec is bound to."""


@dataclass(frozen=True)
class EstimatorFitConfig:
    """What `fit_estimator` simulates and trains (defaults make the shipped estimator)."""

    method: str = "value"
    """value (the paper's), sysid or tracking (the baselines)."""
    critic: str = "builtin"
    """'builtin' (the simulator's shipped V^c), 'fit' (fit a small V^c now), or a critic file."""
    input_spec: str | None = None
    """The critic file's input spec (a YAML/JSON file or a preset name, `travdata.label.critic_spec`), built from
    the simulator's columns (`sim_columns`); None: the builtin 47-value layout."""
    episodes: int = 24
    """Episodes in each rollout set (terrain; flat has `flat_episodes_factor` times as many; each unseen set a
    third)."""
    flat_episodes_factor: int = 4
    """V_flat sees one command per episode, so it needs more (cheap) episodes to cover the command space."""
    settle_s: float = 1.0
    """V_flat ignores each flat episode's first seconds (the robot starts from standing)."""
    bootstrap_tail_s: float = 1.0
    """Seconds at the end of an episode whose mean reward gives the steady-state bootstrap value."""
    episode_s: float = 8.0
    """Simulated seconds per episode."""
    flat_friction: tuple[float, float] = (1.0, 1.0)
    """Friction range of 'flat ground' for V_flat."""
    terrain_frictions: tuple[tuple[float, float], ...] = ((0.6, 1.0), POOL_FRICTION_RANGE)
    """Friction ranges of the complex-terrain rollouts (grass-like, the scenes' pools)."""
    unseen_friction: tuple[float, float] = (0.02, 0.04)
    """Friction below anything in the terrain set: an unseen situation for the sigma report."""
    push_prob_per_s: float = 1.0
    """Push rate of the unseen 'pushes' set."""
    push_speed_m_s: float = 0.8
    dropout: float = 0.1
    """Dropout rate before V_terrain's output layer."""
    epochs: int = 30
    lr: float = 1e-3
    """Adam learning rate of both fits."""
    passes: int = 20
    """n stored in the file."""
    gamma: float | None = None
    """Discount per step; None takes the critic recipe's (0.99 otherwise)."""
    a: float = 1.0
    sigma_zero_factor: float = 3.0
    v_flat_hidden: tuple[int, ...] = (64, 64)
    calibrate_flat: bool = True
    """Shift V_flat so that T_value averages zero on fresh flat-ground walks (`_calibrate_v_flat`); False keeps
    Algorithm 1's V_flat as fitted to the returns."""
    cost_window_s: float = TrotConfig().period_s
    """The file's T window (`travdata.label.cost_window`): one period of the simulated trot, so every frame's T
    weighs every gait phase alike; 0 keeps the per-frame T."""
    seed: int = 0

    def __post_init__(self) -> None:
        check_cost_window(self.cost_window_s, "--cost-window-s")  # before any simulation
        if self.method not in ("value", "sysid", "tracking"):
            raise ConfigError(f"method must be value, sysid or tracking, got {self.method!r}")
        if self.episodes < 3:
            raise ConfigError(f"need at least 3 episodes per rollout set (a held-out split), got {self.episodes}")
        if self.input_spec is not None and self.critic in ("builtin", "fit"):
            raise ConfigError(
                f"--input-spec is for a critic file (--critic FILE); the {self.critic!r} critic reads the builtin "
                "47-value layout"
            )
        if self.input_spec is not None and self.method != "value":
            raise ConfigError(f"--input-spec is for --method value (the critic's inputs), got --method {self.method}")


@dataclass(frozen=True)
class EstimatorFitResult:
    """The written file's checksum, the estimator, and the fit report (JSON-ready)."""

    sha256: str
    estimator: EstimatorFile
    report: dict


def fit_estimator(config: EstimatorFitConfig, out: str | Path) -> EstimatorFitResult:
    """Run Algorithm 1 (or fit a baseline) on simulated rollouts and save the estimator to `out`."""

    spec_file = load_critic_spec(config.input_spec) if config.input_spec is not None else None
    spec = spec_file.spec if spec_file is not None else default_spec()
    bound = _bind_to_sim(spec, spec_file)  # a missing feature fails before simulating
    track = TrackSpec()
    report: dict = {"config": _jsonable(asdict(config)), "command": reproduce_command(config)}
    base = RolloutConfig(n_episodes=config.episodes, episode_s=config.episode_s, seed=config.seed)
    if config.method == "tracking":
        est = EstimatorFile(
            method="tracking", track=track, passes=config.passes, cost_window_s=config.cost_window_s, provenance=report
        )
        return EstimatorFitResult(est.save(out), est, est.provenance)

    if config.method == "sysid":
        terrain = _rollouts(base, frictions=config.terrain_frictions, seed=config.seed + 1)
        est = _fit_sysid(spec, track, terrain, config, report)
        return EstimatorFitResult(est.save(out), est, est.provenance)

    critic, gamma, critic_info = _critic(config)
    _check_critic_size(critic, spec, spec_file, config.critic)
    report["critic"] = critic_info
    report["gamma"] = gamma
    if spec_file is not None:
        report["input_spec"] = _spec_report(spec_file)
    terrain = _rollouts(base, frictions=config.terrain_frictions, seed=config.seed + 1)
    train_cfg = TrainConfig(epochs=config.epochs, lr=config.lr, seed=config.seed)

    held = config.episode_s + 1.0  # one command for the whole episode
    flat = _rollouts(
        base,
        frictions=(config.flat_friction,),
        seed=config.seed,
        n_episodes=config.episodes * config.flat_episodes_factor,
        command_hold_s=(held, held),
    )
    flat_ret = flat.discounted_returns(gamma, values=steady_state_values(flat, gamma, config.bootstrap_tail_s))
    settled = flat.time_s >= config.settle_s
    v_flat = fit_v_flat(
        flat.command[settled], flat_ret[settled], flat.episode[settled], config.v_flat_hidden, train_cfg
    )
    report["v_flat"] = {"r2_train": v_flat.r2_train, "r2_holdout": v_flat.r2_holdout, "steps": int(settled.sum())}
    report["bootstrap"] = f"steady state of the last {config.bootstrap_tail_s:g} s"

    terrain_ret = terrain.discounted_returns(gamma, values=steady_state_values(terrain, gamma, config.bootstrap_tail_s))
    _, hold = split_episodes(terrain.episode, train_cfg.holdout, train_cfg.seed)
    terrain_obs = critic_obs(bound, terrain)
    r2_before = r2_score(_values(critic, terrain_obs[hold]), terrain_ret[hold])
    v_terrain = fine_tune_v_terrain(critic, terrain_obs, terrain_ret, terrain.episode, config.dropout, train_cfg)
    report["v_terrain"] = {
        "r2_holdout_critic_before": r2_before,
        "r2_train": v_terrain.r2_train,
        "r2_holdout": v_terrain.r2_holdout,
        "steps": terrain.n_steps,
        "dropout": config.dropout,
    }

    third = max(4, config.episodes // 3)
    test_cfg = RolloutConfig(n_episodes=third, episode_s=config.episode_s, seed=config.seed + 5)
    if config.calibrate_flat:
        report["v_flat_calibration"] = _calibrate_v_flat(v_flat.net, v_terrain.net, bound, config, test_cfg)
    test = _rollouts(test_cfg, config.terrain_frictions, seed=config.seed + 5, friction_switch_prob=0.0)
    report["test"] = _test_report(critic, v_flat.net, v_terrain.net, test, bound, gamma, config.bootstrap_tail_s)
    sig_seen = mc_dropout(v_terrain.net, critic_obs(bound, test), "closed_form").std
    unseen_mu = _rollouts(test_cfg, (config.unseen_friction,), seed=config.seed + 7)
    pushes = _rollouts(
        test_cfg,
        (config.terrain_frictions[0],),
        seed=config.seed + 8,
        push_prob_per_s=config.push_prob_per_s,
        push_speed_m_s=config.push_speed_m_s,
    )
    sigma = {"seen_test": _summary(sig_seen)}
    for name, data in (("unseen_friction", unseen_mu), ("pushes", pushes)):
        sig = mc_dropout(v_terrain.net, critic_obs(bound, data), "closed_form").std
        sigma[name] = _summary(sig)
        sigma[name]["ratio_to_seen_mean"] = sigma[name]["mean"] / max(sigma["seen_test"]["mean"], 1e-12)
        if name == "pushes":
            sigma[name].update(_after_push(sig, data, 0.5 * config.push_speed_m_s))
    report["sigma"] = sigma
    b = config.a / max(config.sigma_zero_factor * float(np.quantile(sig_seen, 0.95)), 1e-9)
    gains = Gains(config.a, b)
    report["gains"] = {"a": gains.a, "b": gains.b}
    report = _jsonable(report)
    est = EstimatorFile(
        method="value",
        track=track,
        critic_input=spec,  # unbound: relabel binds it to each dataset's joint names
        command_feature=F.ACTION,
        v_flat=v_flat.net,
        v_terrain=v_terrain.net,
        gains=gains,
        passes=config.passes,
        inference="trunk_once",
        seed=config.seed,
        cost_window_s=config.cost_window_s,
        provenance=report,
    )
    return EstimatorFitResult(est.save(out), est, est.provenance)


def reproduce_command(config: EstimatorFitConfig) -> str:
    """The `travdata estimator fit` command line that rebuilds an estimator from `config`'s CLI fields."""
    return (
        f"travdata estimator fit --method {config.method} --critic {config.critic} --episodes {config.episodes} "
        f"--episode-s {config.episode_s} --dropout {config.dropout} --epochs {config.epochs} "
        f"--passes {config.passes} --cost-window-s {config.cost_window_s:g} --seed {config.seed} --out FILE"
        + (f" --input-spec {config.input_spec}" if config.input_spec is not None else "")
        + ("" if config.calibrate_flat else " --no-calibrate-flat")
    )


def sim_columns(columns: dict[str, np.ndarray], velocity: np.ndarray, episode: np.ndarray | None) -> dict:
    """The rollouts' feature columns (N, ...) plus the two a foreign critic's spec may read that they lack.

    - observation.velocity: the body-frame (vx, vy, yaw rate) at the end of the step before, zero on an episode's
      first step (the robot starts standing), i.e. what odometry reports when the observation is taken. The
      rollouts' own `velocity` is measured after the step's physics, 20 ms later than the other columns.
    - locomotion.last_action: an approximation. The simulator's trot controller is no legged_gym policy and has
      no action; its last joint targets are written in legged_gym's action units, (targets - default pose) /
      0.25, JOINT_NAMES order (named, so a spec picks legged_gym's order by name). A critic trained on a policy's
      own actions sees actions of a different controller here; the spec's joint-targets block (see the
      legged_gym-go1 preset's comment) reads the same numbers.
    """
    cols = dict(columns)
    cols[F.VELOCITY] = previous_frame(np.asarray(velocity, dtype=np.float64), episode)
    targets = np.asarray(cols[F.LOCO_JOINT_TARGETS], dtype=np.float64)
    cols[F.LOCO_LAST_ACTION] = (targets - R.DEFAULT_JOINT_POS) / LEGGED_GYM_ACTION_SCALE
    return cols


def sim_feature_table() -> dict[str, dict]:
    """`sim_columns` shaped like LeRobot's meta.features ({name: {"shape", "names"}}), joints named JOINT_NAMES.

    Built from one simulated frame of the standing robot, so it lists exactly the columns the rollouts have.
    """

    model = mujoco.MjModel.from_xml_string(R.robot_mjcf())
    data = mujoco.MjData(model)
    R.reset_to_stand(model, data)
    frame = RobotState(model).state_features(data, np.zeros(3), R.DEFAULT_JOINT_POS, 0.0)
    cols = sim_columns(frame, np.zeros((1, 3)), None)
    joints = (F.JOINT_POSITION, F.JOINT_VELOCITY, F.LOCO_JOINT_TARGETS, F.LOCO_LAST_ACTION)
    return {
        name: {"shape": list(values.shape[1:]) or [1], "names": list(R.JOINT_NAMES) if name in joints else None}
        for name, values in cols.items()
    }


def critic_obs(bound: CriticInputSpec, data) -> np.ndarray:
    """(N, bound.size) float32 critic inputs of rollouts `data`, built by `bound` (a spec bound to
    `sim_feature_table`) from `sim_columns`; for the builtin spec they equal `data.critic_obs`."""
    return bound.build(sim_columns(data.columns, data.velocity, data.episode), data.episode)


def _bind_to_sim(spec: CriticInputSpec, spec_file: CriticSpecFile | None) -> CriticInputSpec:
    """`spec` bound to `sim_feature_table`; ConfigError in one line naming the columns the simulator lacks."""
    table = sim_feature_table()
    missing = [name for name in spec.features if name not in table]
    if missing:
        source = spec_file.source if spec_file is not None else "builtin"
        raise ConfigError(
            f"critic input spec {source}: the simulator has no {', '.join(missing)} (it has {', '.join(table)}); "
            "estimator fit builds the critic's inputs from these columns"
        )
    return bind_to_features(spec, table, SIM_FEATURES)


def _check_critic_size(critic, spec: CriticInputSpec, spec_file: CriticSpecFile | None, source: str) -> None:
    if critic.input_size == spec.size:
        return
    if spec_file is None:
        raise ConfigError(
            f"{source}: the critic reads {critic.input_size} inputs but the builtin layout builds {spec.size}; "
            "give the critic's input spec with --input-spec FILE|PRESET (e.g. legged_gym-go1)"
        )
    raise ConfigError(
        f"{source}: the critic reads {critic.input_size} inputs but the input spec {spec_file.source} builds "
        f"{spec.size}; give the spec the critic was trained with"
    )


def _spec_report(spec_file: CriticSpecFile) -> dict:
    out = {"source": spec_file.source, "name": spec_file.name, "size": spec_file.spec.size}
    if F.LOCO_LAST_ACTION in spec_file.spec.features:
        out["last_action"] = (
            "approximated in simulation by the trot controller's last joint targets, (targets - default pose) / "
            f"{LEGGED_GYM_ACTION_SCALE:g}"
        )
    return out


def steady_state_values(data, gamma: float, tail_s: float) -> np.ndarray:
    """(N,) bootstrap values for `LocomotionRollouts.discounted_returns`: each episode's mean reward over its
    last `tail_s` seconds, divided by (1 - gamma) (the value of going on as it ended); read at time limits only."""
    out = np.zeros(data.n_steps)
    tail = max(1, round(tail_s * CONTROL_HZ))
    ends = np.flatnonzero(data.done)
    starts = np.r_[0, ends[:-1] + 1]
    for first, last in zip(starts, ends, strict=True):
        out[first : last + 1] = float(np.mean(data.reward[max(first, last + 1 - tail) : last + 1])) / (1.0 - gamma)
    return out


def _rollouts(base, frictions, seed: int, **overrides):

    return collect_locomotion_rollouts(replace(base, frictions=tuple(frictions), seed=seed, **overrides))


def _critic(config: EstimatorFitConfig):
    """(ValueNet, gamma, provenance) for the configured critic."""

    if config.critic == "fit":
        cfg = CriticFitConfig(
            rollout=RolloutConfig(
                n_episodes=config.episodes, episode_s=config.episode_s, seed=config.seed + 3, push_prob_per_s=0.1
            ),
            epochs=config.epochs,
            seed=config.seed,
        )
        model, fit_report = fit_critic(cfg)

        net = critic_from_state_dict(model.state_dict(), "critic.", "elu")
        return net, config.gamma or cfg.gamma, {"source": "fit", "report": fit_report.to_dict()}
    if config.critic == "builtin":
        path = builtin_critic_path()
        if not path.is_file():
            raise EstimatorError(
                f"the simulator's critic {path} is not shipped yet; run `travdata sim fit-critic` or pass "
                "--critic fit (fit a small one now) or --critic FILE"
            )
    else:
        path = Path(config.critic)
    gamma = config.gamma or _recipe_gamma(path)
    return load_critic(path), gamma, {"source": str(path), "sha256": file_sha256(path)}


def _recipe_gamma(path: Path) -> float:
    if path.suffix != ".safetensors":
        return 0.99

    recipe = critic_recipe(path)
    return float(recipe.get("config", {}).get("gamma", recipe.get("gamma", 0.99)))


def _fit_sysid(spec, track, terrain, config: EstimatorFitConfig, report: dict) -> EstimatorFile:

    model = fit_sysid(_sysid_signal(spec, track, terrain), terrain.friction, terrain.episode, CONTROL_HZ)
    test_cfg = RolloutConfig(n_episodes=max(4, config.episodes // 3), episode_s=config.episode_s)
    test = _rollouts(test_cfg, config.terrain_frictions, seed=config.seed + 5, friction_switch_prob=0.0)
    pred = model.friction(_sysid_signal(spec, track, test), test.episode, CONTROL_HZ)
    cost = model.cost(pred)
    report["sysid"] = {
        "train_steps": terrain.n_steps,
        "test_steps": test.n_steps,
        "r2_friction_test": r2_score(pred, test.friction),
        "cost_test_friction_ge_0.5": float(cost[test.friction >= 0.5].mean()),
        "cost_test_friction_lt_0.3": float(cost[test.friction < 0.3].mean()),
    }
    return EstimatorFile(
        method="sysid",
        track=track,
        critic_input=spec,
        sysid=model,
        passes=config.passes,
        cost_window_s=config.cost_window_s,
        provenance=_jsonable(report),
    )


def _sysid_signal(spec, track, data) -> np.ndarray:
    cols = dict(data.columns)
    cols[F.VELOCITY] = data.velocity
    return sysid_signal(spec, track, cols)


def _values(net, obs: np.ndarray) -> np.ndarray:

    return plain_forward(net, obs)


def _test_report(critic, v_flat, v_terrain, data, bound: CriticInputSpec, gamma: float, tail_s: float) -> dict:
    """Fit and separation on fresh terrain episodes without friction switches (grass-like vs pool-like)."""

    ret = data.discounted_returns(gamma, values=steady_state_values(data, gamma, tail_s))
    obs = critic_obs(bound, data)
    v_t = plain_forward(v_terrain, obs)
    t_value = plain_forward(v_flat, data.command) - v_t
    t_track = np.linalg.norm(data.command[:, :2] - data.velocity[:, :2], axis=1)
    out: dict = {
        "steps": data.n_steps,
        "r2_v_terrain": r2_score(v_t, ret),
        "r2_critic": r2_score(plain_forward(critic, obs), ret),
    }
    for name, mask in (("friction_ge_0.5", data.friction >= 0.5), ("friction_lt_0.3", data.friction < 0.3)):
        if mask.any():
            out[name] = {
                "return": float(ret[mask].mean()),
                "v_terrain": float(v_t[mask].mean()),
                "t_value": float(t_value[mask].mean()),
                "t_track": float(t_track[mask].mean()),
            }
    return out


def _calibrate_v_flat(v_flat, v_terrain, bound: CriticInputSpec, config: EstimatorFitConfig, rollout_cfg) -> dict:
    """Lower V_flat's output bias by the mean of V_flat - V_terrain on fresh flat-ground walks (in place).

    Algorithm 1 fits V_flat to flat-ground returns and V_terrain to terrain returns. V_terrain sees one frame of
    proprioception, so it shrinks towards the terrain data's mean: it reads firm ground about 0.6 below its
    return and pools about 0.5 above (the fit report's `test` block), and T_value = V_flat - V_terrain is then
    positive everywhere, about 0.9 on firm ground where the paper's estimator reads near zero. One constant,
    measured on flat-ground rollouts with the same changing commands as the terrain ones, puts flat ground at
    zero; T still rises by the same amount from flat ground to a pool. The R^2 in the report are of the fits
    before this shift (V_flat's against the returns). Returned for the fit report: the offset (which is T_value's
    flat-ground mean before the shift), T_value's flat-ground mean after it (about 0), the steps and the seed."""
    flat = _rollouts(rollout_cfg, (config.flat_friction,), seed=config.seed + 9)
    settled = flat.time_s >= config.settle_s
    obs = critic_obs(bound, flat)[settled]
    gap = plain_forward(v_flat, flat.command[settled]) - plain_forward(v_terrain, obs)
    offset = float(gap.mean())
    with torch.no_grad():
        v_flat.head.bias -= offset
    after = plain_forward(v_flat, flat.command[settled]) - plain_forward(v_terrain, obs)
    return {
        "offset": offset,
        "t_value_flat_after": float(after.mean()),
        "steps": int(settled.sum()),
        "seed": config.seed + 9,
    }


def _after_push(sig: np.ndarray, data, jump_m_s: float, window_s: float = 0.5) -> dict:
    """Mean sigma within window_s after each push vs on the other steps of the same rollouts.

    The rollouts do not flag pushes, so a push is a step whose planar body velocity jumps by more than jump_m_s.
    """
    dv = np.r_[0.0, np.linalg.norm(np.diff(data.velocity[:, :2], axis=0), axis=1)]
    same_episode = np.r_[False, data.episode[1:] == data.episode[:-1]]
    starts = np.flatnonzero((dv > jump_m_s) & same_episode)
    after = np.zeros(len(sig), dtype=bool)
    for i in starts:
        after[i : i + round(window_s * CONTROL_HZ)] = True
    if not after.any() or after.all():
        return {"pushes_detected": len(starts)}
    return {
        "pushes_detected": len(starts),
        "mean_within_0.5s_after_push": float(sig[after].mean()),
        "mean_other_steps": float(sig[~after].mean()),
        "ratio_after_push": float(sig[after].mean() / max(sig[~after].mean(), 1e-12)),
    }


def _summary(x: np.ndarray) -> dict:
    return {"mean": float(np.mean(x)), "p95": float(np.quantile(x, 0.95)), "n": len(x)}


def _jsonable(obj):
    """Nested dicts/tuples as JSON-ready lists, non-finite floats as None (strict JSON has no NaN)."""
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    return obj


__all__ = [
    "LEGGED_GYM_ACTION_SCALE",
    "EstimatorFitConfig",
    "EstimatorFitResult",
    "critic_obs",
    "fit_estimator",
    "reproduce_command",
    "sim_columns",
    "sim_feature_table",
    "steady_state_values",
]
