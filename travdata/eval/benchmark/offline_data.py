"""Stage 3: record offline data with both demonstrators, convert it, relabel it, embed its frames.

Every step goes through the path a real user's data takes: `travdata.sim.record.record` writes ROS2 MCAP
logs (what `travdata sim record` does), `travdata.io.convert.convert_many.convert_logs` turns them into a LeRobot
dataset (`travdata convert logs`), `travdata.label.relabel.relabel_dataset` adds traversability and rewards
(`travdata relabel rewards`). Each product is its own content-addressed stage, so the estimator study
relabels one converted dataset three times and the data study converts subsets of the same logs.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

from travdata.errors import ConfigError
from travdata.eval.benchmark.depth_planner import DEPTH_ENCODER_FILE, DepthPlannerPolicy
from travdata.eval.benchmark.envs import TRAIN_GOALS, TRAIN_SCENE, camera, cycle, env_config
from travdata.eval.benchmark.profile import BenchmarkProfile
from travdata.eval.benchmark.store import StageStore
from travdata.eval.encoders import AutoencoderConfig, EncoderSpec, load_encoder, save_encoder, train_colour_encoder
from travdata.eval.estimator_fit import EstimatorFitConfig, fit_estimator
from travdata.eval.planner.embeddings import embed_dataset
from travdata.io import features as F
from travdata.io.convert.convert_log import ConvertOptions
from travdata.io.convert.convert_many import convert_logs, quiet_encoders
from travdata.io.convert.dataset_features import DepthStorage
from travdata.io.convert.mapping import load_mapping
from travdata.io.dataset import LocalDataset
from travdata.io.logs.open_log import group_logs
from travdata.label.estimator_file import file_sha256, load_estimator, resolve_estimator_path
from travdata.label.relabel import relabel_dataset
from travdata.sim.demonstrators import PolicyDemonstrator, make_demonstrator
from travdata.sim.record import record
from travdata.sim.scene import generate_scene

SOURCES = {"mixed": ("human", "depth"), "human": ("human",), "depth": ("depth",)}
"""Offline data sources of the data study -> demonstrators whose logs they hold."""
ESTIMATORS = ("ours", "tracking", "sysid")
"""Estimators of the estimator study."""
DATASET = "dataset"
"""Dataset folder inside a convert / relabel stage folder."""
EMBEDDINGS_FILE = "embeddings.npz"
"""The embeddings inside an embeddings stage folder (travdata.eval.planner.DatasetEmbeddings.save)."""


COLOUR_BATCH = 32
"""Minibatch of the colour autoencoder (in OfflineData.colour_key)."""
LOG_SEEDS_PER_STAGE_SEED = 1000
"""Noise seeds of stage seed s's logs start at s * this (so no two stage seeds share one)."""


def log_plan(profile: BenchmarkProfile, stage_seed: int = 0) -> list[dict[str, Any]]:
    """Which logs Stage 3 records: demonstrator, goal sequence and noise seed of each.

    The noise seeds follow the stage seed, so with `--reseed-stages` each learner seed's human stand-in
    demonstrations differ too (not only the depth planner's); stage seed 0 keeps seeds 0, 1, ...
    """
    plan = []
    for demo, n in (("human", profile.human_logs), ("depth", profile.depth_logs)):
        for i, goal in enumerate(cycle(TRAIN_GOALS, n)):
            seed = LOG_SEEDS_PER_STAGE_SEED * stage_seed + i
            plan.append({"demonstrator": demo, "goal_index": goal, "seed": seed, "name": f"{demo}_{i:02d}.mcap"})
    return plan


def record_logs(
    out: Path,
    profile: BenchmarkProfile,
    depth_stage: Path,
    on_log: Callable[[], None] | None = None,
    stage_seed: int = 0,
) -> dict[str, Any]:
    """Record every log of `log_plan` into `out` (ROS2 MCAP); returns per-log summaries."""

    policy = DepthPlannerPolicy(depth_stage, profile)
    summaries = []
    for entry in log_plan(profile, stage_seed):
        demo = (
            make_demonstrator("human")
            if entry["demonstrator"] == "human"
            else PolicyDemonstrator(policy, profile.max_delta)
        )
        s = record(
            out / entry["name"],
            scene=generate_scene(TRAIN_SCENE, None, entry["goal_index"]),
            demonstrator=demo,
            seconds=profile.log_s,
            seed=entry["seed"],
            camera=camera(profile),
            planner_config=env_config(profile, TRAIN_SCENE),
        )
        summaries.append(
            {
                **entry,
                "seconds": s.seconds,
                "goals_reached": s.goals_reached,
                "pool_time_s": s.pool_time_s,
                "collisions": s.collision_count,
                "path_length_m": s.path_length_m,
                "fallen": s.fallen,
            }
        )
        if on_log is not None:
            on_log()
    return {"logs": summaries}


def convert(out: Path, logs_dir: Path, source: str, profile: BenchmarkProfile) -> dict[str, Any]:
    """Convert the logs of `source` (see SOURCES) into one LeRobot dataset at out/DATASET (5 fps)."""

    if source not in SOURCES:
        raise ConfigError(f"unknown offline data source {source!r}; choose one of {sorted(SOURCES)}")
    paths = [logs_dir / e["name"] for e in log_plan(profile) if e["demonstrator"] in SOURCES[source]]
    quiet_encoders()
    # The depth video's range is the simulated camera's, so no recorded depth is clipped (8.19 m clipped 8-10 m).
    options = ConvertOptions(fps=5.0, depth=DepthStorage(max_m=camera(profile).max_depth_m))
    result = convert_logs(group_logs(paths), out / DATASET, load_mapping("go1"), options, workers=1, executor="inline")
    return {
        "frames": sum(s.frames for s in result.summaries),
        "episodes": sum(s.episodes for s in result.summaries),
        "logs": [p.name for p in paths],
    }


def make_estimator_file(out: Path, name: str, profile: BenchmarkProfile) -> dict[str, Any]:
    """The estimator file of study arm `name`: ours (the shipped one), tracking, or a fitted SysID."""

    target = out / "estimator.safetensors"
    if name == "ours":
        loaded = load_estimator("builtin")
        shutil.copyfile(loaded.path, target)
        return {"method": "value", "sha256": loaded.sha256}
    if name not in ESTIMATORS:
        raise ConfigError(f"unknown estimator {name!r}; choose one of {ESTIMATORS}")
    # The fit's own defaults (24 episodes of 8 s, as for the shipped estimator); tiny keeps CI fast.
    fit = (
        EstimatorFitConfig(method=name, episodes=6, episode_s=6.0)
        if profile.name == "tiny"
        else EstimatorFitConfig(method=name)
    )
    result = fit_estimator(fit, target)
    return {"method": name, "sha256": result.sha256, "report": result.report}


def relabel(out: Path, dataset_dir: Path, estimator_file: Path) -> dict[str, Any]:
    """Relabel the dataset with the estimator file into out/DATASET (the `travdata relabel rewards` path).

    Its statistics are those `relabel_dataset` writes: recomputed from the files in their stored units.
    """

    report = relabel_dataset(dataset_dir / DATASET, out / DATASET, load_estimator(estimator_file))
    return {"frames": report.frames, "episodes": report.episodes, "summary": report.record["summary"]}


def train_colour(out: Path, dataset_dir: Path, profile: BenchmarkProfile, seed: int = 0) -> dict[str, Any]:
    """Self-supervised colour encoder (autoencoder) on the dataset's colour frames -> out/rgb_encoder."""
    rgb = LocalDataset(dataset_dir / DATASET).frames([F.RGB])[F.RGB]  # (N, H, W, 3) uint8, episode then frame
    spec = EncoderSpec("rgb", profile.image_size, profile.embed_dim, profile.channels)
    module, losses = train_colour_encoder(
        rgb, spec, AutoencoderConfig(steps=profile.colour_steps, batch_size=COLOUR_BATCH, seed=seed)
    )
    digest = save_encoder(out / "rgb_encoder.safetensors", module)
    return {"digest": digest, "loss_first": losses[0], "loss_last": losses[-1], "frames": len(rgb)}


def embed(out: Path, relabelled_dir: Path, depth_encoder: Path, rgb_encoder: Path) -> dict[str, Any]:
    """Per-frame depth and colour embeddings of a relabelled dataset -> out/embeddings.npz.

    Rows by episode then frame: the order read_planner_columns gives the Stage-4 runs that use these.
    """
    emb = embed_dataset(relabelled_dir / DATASET, load_encoder(depth_encoder), load_encoder(rgb_encoder))
    emb.save(out / EMBEDDINGS_FILE)
    return {"frames": len(emb)}


class OfflineData:
    """Builds (and reuses) every Stage-3 product in a StageStore."""

    def __init__(self, store: StageStore, profile: BenchmarkProfile, depth_key: dict, depth_dir: Path) -> None:
        self.store, self.profile, self.depth_key, self.depth_dir = store, profile, depth_key, depth_dir
        p = profile.to_dict()
        self.logs_key = {
            "stage": "logs",
            # 2: recordings are PlannerEnv episodes (commands on the planner steps, one more control period);
            # 3: the human stand-in's noise seeds follow the stage seed (log_plan)
            "version": 3,
            "depth": depth_key,
            **{
                k: p[k]
                for k in ("human_logs", "depth_logs", "log_s", "camera_width", "camera_height", "frames", "max_delta")
            },
        }

    def logs(self, on_log: Callable[[], None] | None = None) -> Path:
        return self.store.run(
            "logs",
            self.logs_key,
            lambda out: record_logs(out, self.profile, self.depth_dir, on_log, int(self.depth_key["seed"])),
        )[0]

    def dataset_key(self, source: str) -> dict:
        # 2: depth stored over the camera's 10 m range (version 1 clipped it at 8.19 m); 3: frames on planner steps;
        # 4: depth video in closed GOPs (io.dataset.writer.X265_DEPTH_PARAMS)
        return {"stage": "dataset", "version": 4, "logs": self.logs_key, "source": source}

    def dataset(self, source: str) -> Path:
        logs = self.logs()
        return self.store.run(
            "dataset", self.dataset_key(source), lambda out: convert(out, logs, source, self.profile)
        )[0]

    def estimator_key(self, name: str) -> dict:
        # 2: the shipped critic refitted on the slip-sensitive locomotion reward and pool friction 0.05-0.1;
        # 3: ours is identified by the shipped file's checksum, so refitting it is a new stage by itself;
        # 4: the fitted baselines average T over the fit's cost window (one trot period, as the shipped files).
        key: dict[str, Any] = {"stage": "estimator", "version": 4, "name": name, "paper": self.profile.name == "paper"}
        if name == "ours":
            key["sha256"] = file_sha256(resolve_estimator_path("builtin"))
        if name == "sysid":  # only SysID is fitted here; its rollout budget is part of its identity
            key["fit"] = "6x6s" if self.profile.name == "tiny" else "24x8s"
        return key

    def estimator(self, name: str) -> Path:
        out = self.store.run(
            "estimator", self.estimator_key(name), lambda o: make_estimator_file(o, name, self.profile)
        )[0]
        return out / "estimator.safetensors"

    def relabelled_key(self, source: str, estimator: str) -> dict:
        return {
            "stage": "relabel",
            # 2: next.reward/next.done at frame t describe the step from t (LeRobot's convention);
            # 3: statistics recomputed in the stored unit (depth stats were 10^6 too large), per-episode stats kept;
            # 4: the shared planner reward (per-step terms, arrivals from the recorded goal, done at the last goal)
            "version": 4,
            "dataset": self.dataset_key(source),
            "estimator": self.estimator_key(estimator),
        }

    def relabelled(self, source: str, estimator: str) -> Path:
        ds, est = self.dataset(source), self.estimator(estimator)
        return self.store.run("relabel", self.relabelled_key(source, estimator), lambda out: relabel(out, ds, est))[0]

    def colour_key(self) -> dict:
        p = self.profile.to_dict()
        return {
            "stage": "rgb_encoder",
            "version": 1,
            "dataset": self.dataset_key("mixed"),
            "batch_size": COLOUR_BATCH,
            **{k: p[k] for k in ("image_size", "embed_dim", "channels", "colour_steps")},
        }

    def colour_encoder(self) -> Path:
        ds = self.dataset("mixed")
        out = self.store.run("rgb_encoder", self.colour_key(), lambda o: train_colour(o, ds, self.profile))[0]
        return out / "rgb_encoder.safetensors"

    def depth_encoder(self) -> Path:

        return self.depth_dir / DEPTH_ENCODER_FILE

    def embeddings_key(self, source: str, estimator: str) -> dict:
        return {
            "stage": "embeddings",
            "version": 1,
            "relabelled": self.relabelled_key(source, estimator),
            "rgb": self.colour_key(),
            "depth": self.depth_key,
        }

    def embeddings(self, source: str, estimator: str) -> Path:
        rel, rgb = self.relabelled(source, estimator), self.colour_encoder()
        out = self.store.run(
            "embeddings", self.embeddings_key(source, estimator), lambda o: embed(o, rel, self.depth_encoder(), rgb)
        )[0]
        return out / EMBEDDINGS_FILE

    def prepare(self, source: str, estimator: str) -> dict[str, str]:
        """Everything a Stage-4 run of this data cell needs, as paths (JSON-ready, for worker processes)."""
        return {
            "relabelled": str(self.relabelled(source, estimator) / DATASET),
            "embeddings": str(self.embeddings(source, estimator)),
            "depth_encoder": str(self.depth_encoder()),
            "rgb_encoder": str(self.colour_encoder()),
            "estimator_file": str(self.estimator(estimator)),
        }


__all__ = ["DATASET", "EMBEDDINGS_FILE", "ESTIMATORS", "SOURCES", "OfflineData", "log_plan"]
