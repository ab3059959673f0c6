"""One reward online and offline: a simulated episode's env rewards equal its converted and relabelled log's.

A greedy run reaches two goals (the first mid-run, the second ends it) across a pool; `travdata.sim.record`
steps the planner environment and keeps what it returned per step, `convert_logs` turns the log into a 5 Hz
LeRobot dataset and `relabel_dataset` scores it. Tolerance: 1e-4 on rewards (the dataset stores pose and
proprioception as float32; measured differences are about 1e-6), exact on done flags and arrivals.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from travdata.eval.benchmark.adapters import OnlineTerrainCost
from travdata.io import features as F
from travdata.io.convert.convert_log import ConvertOptions
from travdata.io.convert.convert_many import convert_logs
from travdata.io.convert.mapping import load_mapping
from travdata.io.dataset import LocalDataset
from travdata.io.logs.open_log import group_logs
from travdata.label.cost_window import causal_window_mean, window_frames
from travdata.label.estimator_file import load_estimator
from travdata.label.relabel import RelabelSettings, relabel_dataset
from travdata.label.rewards import dataset_arrivals
from travdata.sim.camera import CameraConfig
from travdata.sim.planner_env import PlannerEnvConfig
from travdata.sim.record import EnvSteps, record
from travdata.sim.scene import Pool, SceneSpec

CAMERA = CameraConfig(width=32, height=24)
SPEC = SceneSpec(
    name="constructed", seed=0, goal_seed=0, arena_half_m=6.0, start=(0.0, 0.0, 0.0),
    goals=((1.3, 0.3), (2.0, 1.5)), pools=(Pool("disk", 1.5, 0.8, 0.0, (0.6,), 0.1),),
)
REWARD_ATOL = 1e-4
LABELS = [
    "next.reward", "next.done", "reward.goal", "reward.fov", "reward.terrain", "timestamp", F.ACTION, F.POSE, F.GOAL,
    F.TRAV_SIGMA, F.TRAV_WEIGHT,
]


class _SideCosts:
    """The env's terrain hook (builtin, closed form) that also logs T of other estimators on the same state."""

    def __init__(self) -> None:
        self.main = OnlineTerrainCost(load_estimator("builtin").estimator, inference="closed_form")
        self.others = {
            "builtin:tracking": OnlineTerrainCost(load_estimator("builtin:tracking").estimator),
            "builtin:sysid": OnlineTerrainCost(load_estimator("builtin:sysid").estimator),  # 1 s history window
            "builtin": OnlineTerrainCost(load_estimator("builtin").estimator),  # the file's trunk_once, 20 passes
        }
        self.logged: dict[str, list[float]] = {k: [] for k in self.others}

    def __call__(self, world, command) -> float:
        for name, hook in self.others.items():
            self.logged[name].append(hook(world, command))
        return self.main(world, command)


def _run(base: Path, seconds: float, hook) -> tuple[EnvSteps, Path]:
    log = base / "run.mcap"
    summary = record(
        log, scene=SPEC, demonstrator="greedy", seconds=seconds, seed=0, camera=CAMERA,
        planner_config=PlannerEnvConfig(scene=SPEC.name, camera=CAMERA), terrain_cost=hook,
    )
    assert not summary.fallen and summary.steps is not None
    convert_logs(group_logs([log]), base / "dataset", load_mapping("go1"), ConvertOptions(fps=5), executor="inline")
    return summary.steps, base / "dataset"


def _labels(dataset: Path, out: Path, estimator: str, inference: str | None) -> dict[str, np.ndarray]:
    relabel_dataset(dataset, out, load_estimator(estimator), RelabelSettings(inference=inference))
    dataset = LocalDataset(out, check_videos=False)
    cols, episode = dataset.columns(LABELS), dataset.episode_index
    assert np.unique(episode).size == 1
    return {k: v.reshape(len(v), -1).squeeze(1) if v.ndim > 1 and v.shape[1] == 1 else v for k, v in cols.items()}


@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    base = tmp_path_factory.mktemp("agree")
    hook = _SideCosts()
    # a window longer than the hook's default history (3 s = 15 frames at 5 Hz, the run has 60)
    long_window = base / "tracking-3s.safetensors"
    dataclasses.replace(load_estimator("builtin:tracking").estimator, cost_window_s=3.0).save(long_window)
    hook.others[str(long_window)] = OnlineTerrainCost(load_estimator(long_window).estimator)
    hook.logged[str(long_window)] = []
    steps, dataset = _run(base, 12.0, hook)
    labels = _labels(dataset, base / "relabelled", "builtin", "closed_form")
    return steps, labels, hook, dataset, base


def test_frames_line_up_with_the_planner_steps(full_run):
    steps, labels, *_ = full_run
    n = len(steps.reward)
    assert len(labels["timestamp"]) == n + 1  # the frame each step leaves, and the last step's end frame
    np.testing.assert_allclose(labels["timestamp"][:n], steps.start_s, atol=1e-6)
    np.testing.assert_allclose(labels[F.ACTION][:n], steps.command, atol=1e-6)  # the command each step tracked


def test_every_transitions_reward_equals_the_environments(full_run):
    steps, labels, *_ = full_run
    n = len(steps.reward)
    np.testing.assert_allclose(labels["next.reward"][:n], steps.reward, rtol=0, atol=REWARD_ATOL)
    for name in ("goal", "fov", "terrain"):
        np.testing.assert_allclose(labels[f"reward.{name}"][:n], steps.terms[name], rtol=0, atol=REWARD_ATOL)
    assert np.ptp(steps.terms["terrain"]) > 0.05, "the run must cross ground of different cost"
    assert not steps.terms["collision"].any()


def test_every_transitions_done_flag_equals_the_environments(full_run):
    steps, labels, *_ = full_run
    n = len(steps.reward)
    np.testing.assert_array_equal(labels["next.done"][:n].astype(bool), steps.terminated)
    assert steps.terminated[-1] and not steps.terminated[:-1].any()  # the run ends at its last goal
    assert labels["next.done"][n]  # the episode's last frame starts no step


def test_arrivals_are_read_on_the_same_steps(full_run):
    steps, labels, *_ = full_run
    n = len(steps.reward)
    episode = np.zeros(n + 1, dtype=int)
    arrived, _ = dataset_arrivals(labels[F.POSE], labels[F.GOAL], episode, RelabelSettings().weights.arrive_radius_m)
    np.testing.assert_array_equal(arrived[:n], steps.arrived)
    assert np.flatnonzero(steps.arrived).tolist()[1:] == [n - 1]  # a mid-run arrival, then the one ending the run
    assert steps.arrived.sum() == 2


@pytest.mark.parametrize(("estimator", "tol"), [("builtin:tracking", 1e-5), ("builtin:sysid", 1e-4)])
def test_terrain_cost_online_and_offline(full_run, estimator, tol):
    """T the relabel computes for each step's frame vs T the online hook gave at that step's start:
    deterministic estimators agree to float32 rounding."""
    steps, _, hook, dataset, base = full_run
    n = len(steps.reward)
    labels = _labels(dataset, base / f"relabelled-{estimator}", estimator, None)
    diff = np.abs(-labels["reward.terrain"][:n] - np.asarray(hook.logged[estimator]))
    print(f"{estimator}: |T_online - T_offline| mean {diff.mean():.2e}, max {diff.max():.2e} over {n} steps")
    assert diff.max() <= tol


def test_a_window_longer_than_the_default_history_agrees_online_and_offline(full_run):
    steps, _, hook, dataset, base = full_run
    n = len(steps.reward)
    name = str(base / "tracking-3s.safetensors")
    labels = _labels(dataset, base / "relabelled-tracking-3s", name, None)
    online = np.asarray(hook.logged[name])
    diff = np.abs(-labels["reward.terrain"][:n] - online)
    assert n > 15 and diff.max() <= 1e-5, diff.max()


def test_sampled_mc_dropout_differs_online_and_offline_by_its_sampling_error_only(full_run):
    """The file's sampled MC dropout (trunk_once, n passes) draws a frame's masks by its place in the batch,
    which differs online and offline, so T differs by the sampling error of two n-pass means: per frame
    w1 sigma sqrt(2 / n) standard deviations, sigma and w1 from the closed-form relabel. The mean absolute
    difference must be what that predicts (sqrt(2 / pi) of it), not more (a systematic difference) and not
    far less (the same masks twice would hide a real difference)."""
    steps, exact, hook, dataset, base = full_run
    n = len(steps.reward)
    passes = load_estimator("builtin").estimator.passes
    labels = _labels(dataset, base / "relabelled-builtin-sampled", "builtin", None)
    diff = np.abs(-labels["reward.terrain"][:n] - np.asarray(hook.logged["builtin"]))
    sd = exact[F.TRAV_WEIGHT][:n] * exact[F.TRAV_SIGMA][:n] * np.sqrt(2.0 / passes)
    # T is the mean over the file's window: k independent per-frame errors, so the variance of their mean is
    # the window's mean variance over k (k = the frames the window holds so far)
    frames = window_frames(load_estimator("builtin").estimator.cost_window_s, 5.0)
    held = np.minimum(np.arange(1, n + 1), frames)
    sd = np.sqrt(causal_window_mean(sd**2, np.zeros(n, int), frames) / held)
    expected = float(np.sqrt(2.0 / np.pi) * sd.mean())
    print(f"builtin sampled: |T_online - T_offline| mean {diff.mean():.3f} (expected {expected:.3f}) over {n} steps")
    assert 0.5 * expected <= diff.mean() <= 1.5 * expected


def test_a_run_cut_by_its_time_limit_ends_without_done(tmp_path):
    hook = OnlineTerrainCost(load_estimator("builtin:tracking").estimator)
    steps, dataset = _run(tmp_path, 1.6, hook)
    labels = _labels(dataset, tmp_path / "relabelled", "builtin:tracking", None)
    n = len(steps.reward)
    assert n == 8 and not steps.terminated.any()
    np.testing.assert_array_equal(labels["next.done"][:n].astype(bool), steps.terminated)
    np.testing.assert_allclose(labels["next.reward"][:n], steps.reward, rtol=0, atol=REWARD_ATOL)
