"""What one Stage-4 run is: the method, inputs, data cell, seed, profile and the Stage-2/3 artifacts it reads.

A `RunSpec` is built in the driver (`RunSpec.build`), crosses to a pool worker or a Ray task (it pickles, and
`to_dict`/`from_dict` give it as JSON) and is stored in the run's result.json (`to_dict(with_profile=False)`).
Its run id names the run folder: the factors and seed in words, then a digest of everything the result
depends on, so a rerun finds its finished runs and a changed budget or upstream stage starts new ones.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from travdata.errors import ConfigError
from travdata.eval.benchmark.profile import BenchmarkProfile
from travdata.eval.benchmark.store import digest
from travdata.eval.benchmark.studies import Cell

METHODS = ("rlpd", "sac", "sac_bc", "bc", "rlpd_no_offline", "sac_rlpd_critic")
"""The compared learners (the paper's Ours = RLPD, vanilla SAC, SAC with BC loss, BC) and the two controls
(studies.CONTROL_METHODS)."""
INPUTS = {"rgbd": (True, True), "depth": (True, False), "rgb": (False, True)}
"""Inputs arm -> (uses depth embeddings, uses colour embeddings)."""
RUN_KEY_VERSION = 3
"""Part of every run id's digest. 3: runs are also scored on the test scenes at profile.budget_fractions
(result.json's budget_scenes), and every result carries them."""
ARTIFACTS = ("relabelled", "embeddings", "depth_encoder", "rgb_encoder", "estimator_file")
"""The Stage-2/3 artifact paths a run reads (OfflineData.prepare's keys), in result.json's order."""


@dataclass(frozen=True)
class RunSpec:
    """One run: a study cell's factors at one learner seed, its profile and the artifacts it trains on."""

    run_id: str
    """`<method>-<inputs>-<source>-<estimator>-s<seed>-<digest>` (see `build`); the run folder's name."""
    method: str
    """One of METHODS."""
    inputs: str
    """One of INPUTS."""
    source: str
    """Offline data source of the cell (offline_data.SOURCES)."""
    estimator: str
    """Estimator that relabelled the offline data and scores r_terrain online (offline_data.ESTIMATORS)."""
    seed: int
    """Learner seed."""
    profile: BenchmarkProfile
    """Budgets and sizes."""
    relabelled: Path
    """The relabelled LeRobot dataset (Stage 3)."""
    embeddings: Path
    """The .npz of per-frame depth and colour embeddings of that dataset."""
    depth_encoder: Path
    """phi_depth (Stage 2's safetensors file)."""
    rgb_encoder: Path
    """The colour encoder's safetensors file."""
    estimator_file: Path
    """The estimator file of `estimator`."""
    device: str = "cpu"
    """Torch device of the learner (not part of the run id: a run's numbers do not depend on where it ran)."""

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ConfigError(f"run {self.run_id}: unknown method {self.method!r}; choose one of {METHODS}")
        if self.inputs not in INPUTS:
            raise ConfigError(f"run {self.run_id}: unknown inputs {self.inputs!r}; choose one of {tuple(INPUTS)}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ConfigError(f"run {self.run_id}: seed must be a whole number >= 0, got {self.seed!r}")

    @classmethod
    def build(
        cls,
        cell: Cell,
        seed: int,
        profile: BenchmarkProfile,
        artifacts: Mapping[str, str | Path],
        upstream: Mapping[str, Any],
        device: str = "cpu",
    ) -> RunSpec:
        """The run of `cell` at `seed`; its id ends in the digest of `run_key(cell, seed, profile, upstream)`."""
        factors = cell.factors()
        key = run_key(cell, seed, profile, upstream)
        name = f"{factors['method']}-{factors['inputs']}-{factors['source']}-{factors['estimator']}-s{seed}"
        paths = {k: Path(artifacts[k]) for k in ARTIFACTS}
        return cls(run_id=f"{name}-{digest(key)[:10]}", **factors, seed=seed, profile=profile, **paths, device=device)

    @property
    def label(self) -> str:
        """The run id without its digest (progress bars)."""
        return f"{self.method}-{self.inputs}-{self.source}-{self.estimator}-s{self.seed}"

    @property
    def uses_depth(self) -> bool:
        """Whether the learner sees depth embeddings."""
        return INPUTS[self.inputs][0]

    @property
    def uses_rgb(self) -> bool:
        """Whether the learner sees colour embeddings."""
        return INPUTS[self.inputs][1]

    def to_dict(self, with_profile: bool = True) -> dict[str, Any]:
        """JSON-ready fields (paths as strings); result.json's `spec` is this without the profile."""
        out: dict[str, Any] = {
            "run_id": self.run_id,
            "method": self.method,
            "inputs": self.inputs,
            "source": self.source,
            "estimator": self.estimator,
            "seed": self.seed,
        }
        if with_profile:
            out["profile"] = self.profile.to_dict()
        out.update({k: str(getattr(self, k)) for k in ARTIFACTS})
        out["device"] = self.device
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RunSpec:
        """The spec `to_dict()` gave (with its profile); unknown or missing fields are refused (ConfigError)."""
        known = {f.name for f in dataclasses.fields(cls)}
        required = {f.name for f in dataclasses.fields(cls) if f.default is dataclasses.MISSING}
        unknown, missing = sorted(set(data) - known), sorted(required - set(data))
        if unknown or missing:
            raise ConfigError(f"run spec {data.get('run_id', '?')}: unknown fields {unknown}, missing {missing}")
        profile = data["profile"]
        if not isinstance(profile, BenchmarkProfile):
            profile = BenchmarkProfile(**{k: tuple(v) if isinstance(v, list) else v for k, v in profile.items()})
        fields = {k: Path(data[k]) if k in ARTIFACTS else data[k] for k in data if k != "profile"}
        return cls(**fields, profile=profile)


def run_key(cell: Cell, seed: int, profile: BenchmarkProfile, upstream: Mapping[str, Any]) -> dict[str, Any]:
    """Everything a run's result depends on, whose digest ends its run id: the cell's factors, the seed, the
    upstream stage key (the embeddings stage, which holds the relabelling, the encoders and the depth planner),
    the profile without its name, and RUN_KEY_VERSION."""
    p = profile.to_dict()
    return {
        "version": RUN_KEY_VERSION,
        **cell.factors(),
        "seed": seed,
        "upstream": dict(upstream),
        "profile": {k: p[k] for k in p if k != "name"},
    }


__all__ = ["ARTIFACTS", "INPUTS", "METHODS", "RUN_KEY_VERSION", "RunSpec", "run_key"]
