"""Benchmark profiles: every budget of the four stages in one frozen dataclass (tiny, quick, paper).

A profile is part of every stage's content address, so changing a budget retrains what depends on it and
nothing else. `paper` follows the paper's numbers where it gives them (about 2,500 offline transitions,
4,500 online planner steps, UTD 20, 20 goals per test scene); `quick` fits 2 CPU cores in minutes and
`tiny` is the CI smoke budget. Budgets are in planner steps (5 Hz) unless the name says seconds.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from travdata.errors import ConfigError
from travdata.schemas import load_config

ZERO_ALLOWED = frozenset({"depth_start_steps", "start_steps", "colour_steps"})
"""Integer budgets that may be 0 (no warm-up, no colour-encoder training); every other count must be >= 1."""


@dataclass(frozen=True)
class BenchmarkProfile:
    """Budgets and sizes of one benchmark run; see PROFILES."""

    name: str
    """Profile name (recorded in results)."""
    camera_width: int = 64
    """Head camera width, pixels (simulated and recorded)."""
    camera_height: int = 48
    """Head camera height, pixels."""
    frames: int = 2
    """Frames of history per modality in the planner observation (the paper's m + 1 = n + 1)."""
    image_size: int = 32
    """Encoders resize frames to image_size x image_size."""
    embed_dim: int = 16
    """Embedding length of one frame (depth and colour encoders alike)."""
    channels: tuple[int, ...] = (8, 16, 32)
    """Conv widths of both encoders."""
    max_delta: tuple[float, float, float] = (0.2, 0.15, 0.4)
    """Largest command change per planner step (vx, vy, yaw rate); planner actions are this times [-1, 1]."""
    train_episode_s: float = 30.0
    """Episode length of online training in the training scene, simulated seconds."""
    # Stage 2: the depth-only planner.
    depth_steps: int = 600
    """Online planner steps of the depth planner's SAC."""
    depth_start_steps: int = 100
    """Uniform-random warm-up steps of the depth planner."""
    depth_batch: int = 64
    """Minibatch size of the depth planner (its CNN trains on every minibatch)."""
    # Stage 3: offline data.
    human_logs: int = 2
    """Recorded logs of the human stand-in (each a different goal sequence)."""
    depth_logs: int = 2
    """Recorded logs of the depth planner."""
    log_s: float = 40.0
    """Simulated seconds per recorded log (5 frames per second after conversion)."""
    colour_steps: int = 150
    """Autoencoder steps of the self-supervised colour encoder."""
    # Stage 4: the compared learners.
    online_steps: int = 400
    """Online planner steps of every method that learns online (the same budget for all)."""
    start_steps: int = 50
    """Warm-up steps before updates (random actions for SAC; RLPD and SAC + BC act from the start)."""
    utd: int = 1
    """Critic updates per environment step (paper: 20)."""
    batch: int = 128
    """Minibatch size of one critic update."""
    rlpd_critics: int = 10
    """RLPD's critic ensemble size (RLPD's default 10; DroQ, which the paper names, uses 2 with dropout)."""
    hidden: tuple[int, ...] = (128, 128)
    """Hidden widths of actors and critics."""
    bc_steps: int = 400
    """Gradient steps of BC (offline only)."""
    curve_points: int = 3
    """Evaluations along training (the learning curve)."""
    curve_episode_s: float = 15.0
    """Length of one learning-curve evaluation episode in the training scene."""
    budget_fractions: tuple[float, ...] = ()
    """Fractions of the training budget (online steps; gradient steps for BC) after which a learner is also
    scored on the test scenes, besides at the end (the sample-efficiency curve). Each must fall on a
    learning-curve chunk's end: fraction x curve_points a whole number."""
    # Evaluation.
    eval_goals: int = 2
    """Goals per test scene; each is one episode from the start pose (paper: 20)."""
    goal_timeout_s: float = 25.0
    """An episode that has not reached its goal after this long counts as a failure."""

    def __post_init__(self) -> None:
        problems = _field_problems(self)
        if isinstance(self.rlpd_critics, int) and self.rlpd_critics < 2:
            problems.append(f"rlpd_critics={self.rlpd_critics} must be >= 2 (the TD target is a minimum over 2)")
        if len(self.max_delta) != 3:
            problems.append(f"max_delta={list(self.max_delta)} must have 3 values (vx, vy, yaw rate)")
        problems += _budget_problems(self)
        if isinstance(self.image_size, int) and self.image_size % (2 ** len(self.channels)):
            problems.append(f"image_size={self.image_size} must be a multiple of {2 ** len(self.channels)}")
        if problems:
            raise ConfigError(f"invalid benchmark profile {self.name!r}: " + "; ".join(problems))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready fields (tuples as lists)."""
        return {k: list(v) if isinstance(v, tuple) else v for k, v in dataclasses.asdict(self).items()}

    def with_overrides(self, **overrides: Any) -> BenchmarkProfile:
        """A copy with some fields changed (unknown names are refused)."""
        known = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise ConfigError(f"unknown profile fields {unknown}; known: {sorted(known)}")
        return dataclasses.replace(self, **overrides)


def _is_int(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_positive(value: object) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value) and value > 0


def _budget_problems(profile: BenchmarkProfile) -> list[str]:
    """budget_fractions: increasing, strictly between 0 and 1, each at a learning-curve chunk's end."""
    fractions = profile.budget_fractions
    if not all(_is_positive(f) for f in fractions):
        return [f"budget_fractions={list(fractions)} must hold numbers between 0 and 1"]
    problems = []
    if list(fractions) != sorted(set(fractions)) or any(not 0 < f < 1 for f in fractions):
        problems.append(f"budget_fractions={list(fractions)} must increase strictly and lie between 0 and 1")
    if not _is_int(profile.curve_points):
        return problems
    off_chunk = [f for f in fractions if abs(f * profile.curve_points - round(f * profile.curve_points)) > 1e-9]
    if off_chunk:
        problems.append(
            f"budget_fractions {off_chunk} do not fall on a learning-curve chunk's end with curve_points="
            f"{profile.curve_points} (fraction x curve_points must be a whole number)"
        )
    return problems


def budget_chunks(profile: BenchmarkProfile) -> dict[int, float]:
    """Finished-chunk count -> budget fraction, for the fractions of `budget_fractions` (the end is not in it)."""
    return {round(f * profile.curve_points): float(f) for f in profile.budget_fractions}


def _field_problems(profile: BenchmarkProfile) -> list[str]:
    """Type and range of every budget: counts are integers >= 1 (>= 0 in ZERO_ALLOWED), seconds and deltas
    finite and > 0, widths non-empty lists of integers >= 1. Checked in code because JSON Schema cannot
    reject NaN and profiles are also built in Python."""
    problems = []  # human_logs, depth_logs >= 1 as well: the data study needs both sources
    for f in dataclasses.fields(profile):
        value = getattr(profile, f.name)
        if f.name == "name":
            continue
        if f.type == "int":
            low = 0 if f.name in ZERO_ALLOWED else 1
            if not _is_int(value) or value < low:
                problems.append(f"{f.name}={value!r} must be an integer >= {low}")
        elif f.type == "float":
            if not _is_positive(value):
                problems.append(f"{f.name}={value!r} must be a finite number > 0")
        elif f.type.startswith("tuple[int"):
            if not value or not all(_is_int(v) and v >= 1 for v in value):
                problems.append(f"{f.name}={list(value)!r} must be a non-empty list of integers >= 1")
        elif f.name == "budget_fractions":
            continue  # _budget_problems
        elif f.type.startswith("tuple[float") and not all(_is_positive(v) for v in value):
            problems.append(f"{f.name}={list(value)!r} must hold finite numbers > 0")
    return problems


PROFILES: dict[str, BenchmarkProfile] = {
    "tiny": BenchmarkProfile(
        name="tiny",
        depth_steps=40,
        depth_start_steps=20,
        depth_batch=16,
        human_logs=1,
        depth_logs=1,
        log_s=8.0,
        colour_steps=10,
        online_steps=30,
        start_steps=10,
        batch=32,
        hidden=(32, 32),
        bc_steps=30,
        curve_points=2,
        budget_fractions=(0.5,),
        curve_episode_s=2.0,
        eval_goals=1,
        goal_timeout_s=3.0,
        train_episode_s=6.0,
    ),
    "quick": BenchmarkProfile(
        name="quick",
        depth_steps=1500,
        depth_start_steps=200,
        log_s=60.0,
        colour_steps=300,
        online_steps=1600,
        start_steps=100,
        utd=2,
        bc_steps=1600,
        curve_points=4,
        budget_fractions=(0.25, 0.5),
        eval_goals=3,
        goal_timeout_s=40.0,
    ),
    "paper": BenchmarkProfile(
        # The paper's numbers: ~2,500 offline transitions (10 logs x 50 s x 5 Hz), 4,500 online steps
        # (15 min of robot time), UTD 20, 20 goals per test scene, DroQ's two dropout critics. Encoder sizes
        # and the depth planner's budget are travdata's own (the paper trains that planner with PPO in Isaac
        # Gym and gives no budget); they are the quick profile's, which a 2-core machine trains in minutes.
        name="paper",
        train_episode_s=60.0,
        depth_steps=8000,
        depth_start_steps=500,
        depth_batch=256,
        human_logs=5,
        depth_logs=5,
        log_s=50.0,
        colour_steps=2000,
        online_steps=4500,
        start_steps=0,
        utd=20,
        batch=256,
        hidden=(256, 256),
        rlpd_critics=2,
        bc_steps=20_000,
        curve_points=12,
        budget_fractions=(0.25, 0.5),
        curve_episode_s=40.0,
        eval_goals=20,
        goal_timeout_s=60.0,
    ),
}
"""The shipped profiles: `tiny` (CI), `quick` (2 CPU cores, minutes) and `paper` (the paper's budgets)."""


def get_profile(name: str) -> BenchmarkProfile:
    """The profile called `name`."""
    if name not in PROFILES:
        raise ConfigError(f"unknown profile {name!r}; choose one of {sorted(PROFILES)}")
    return PROFILES[name]


def config_overrides(path: Path) -> dict[str, Any]:
    """Profile field overrides from the YAML file `path` (schemas/benchmark_config.schema.json; unknown keys,
    YAML errors, NaN and infinity are refused with one line naming the file)."""
    data = load_config(path, "benchmark_config", "benchmark config")
    return {k: tuple(v) if isinstance(v, list) else v for k, v in data.items()}


def load_profile(name: str, config: Path | None = None) -> BenchmarkProfile:
    """The profile called `name`, with the overrides of the YAML file `config` when given."""
    profile = get_profile(name)
    if config is None:
        return profile
    overrides = config_overrides(config)
    try:
        return profile.with_overrides(**overrides)
    except ConfigError as exc:
        raise ConfigError(f"benchmark config {config}: {exc}") from None


__all__ = ["PROFILES", "BenchmarkProfile", "budget_chunks", "config_overrides", "get_profile", "load_profile"]
