"""Stage fingerprints: a numeric summary of every benchmark stage's output, and the guard on its cache key.

Every stage is stored under a key holding a hand-bumped `version` (store.StageStore). When a code change alters
what a stage produces and nobody bumps that version, a rerun reuses a stale folder. The guard builds every
stage on a small profile (`fingerprint_profile`: tiny with shorter logs), summarises each output in numbers
(curves, counts, column sums, weight statistics, embedding means; never timings or paths), and compares them
with the record in tests/eval/data/stage_fingerprints.json:

- same key, different fingerprint: the stage's output changed but its key did not -> bump its version;
- different key (a version bump, or a change of the config or of a stage it depends on) -> re-record.

Re-record with `python -m travdata.eval.benchmark.fingerprint --record`; `--check` compares without writing.
Numbers are compared within REL_TOL / ABS_TOL; torch runs on one thread while the stages are built, so a
machine's core count does not change the reductions' order.
"""

from __future__ import annotations

import argparse
import inspect
import json
import math
import sys
import tempfile
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager, suppress
from dataclasses import dataclass, fields, is_dataclass
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import torch
from safetensors import safe_open

from travdata.eval.benchmark import depth_planner
from travdata.eval.benchmark.offline_data import DATASET, OfflineData
from travdata.eval.benchmark.profile import BenchmarkProfile, get_profile
from travdata.eval.benchmark.run_spec import RunSpec, run_key
from travdata.eval.benchmark.runs import RESULT_FILE, run_job
from travdata.eval.benchmark.store import StageStore, digest
from travdata.eval.benchmark.studies import Cell
from travdata.io.dataset import LocalDataset
from travdata.io.logs.open_log import discover_log, open_log
from travdata.io.provenance import current_provenance

REPO_ROOT = Path(__file__).resolve().parents[3]
RECORD_FILE = REPO_ROOT / "tests" / "eval" / "data" / "stage_fingerprints.json"
"""The recorded fingerprints (in a source checkout)."""
RECORD_COMMAND = "python -m travdata.eval.benchmark.fingerprint --record"
FORMAT = "travdata.stage_fingerprints/1"
PROFILE_OVERRIDES: dict[str, Any] = {"log_s": 4.0}
"""The tiny profile, with shorter recorded logs (the guard runs in CI)."""
SEED = 0
"""Stage seed and learner seed of every stage built."""
SOURCE, ESTIMATOR = "mixed", "ours"
"""The data cell built (the paper's choice; the other arms are the same code on other inputs)."""
RUN_METHODS = ("rlpd", "bc")
"""Stage-4 runs built: one of the online loop (RLPD), one of the offline loop (BC)."""
BASELINE_ESTIMATORS = ("tracking", "sysid")
"""The estimator study's baselines: their estimator stage (SysID is fitted there) and the relabelling with them
are fingerprinted too, so a change to either is caught like one to ours."""
STAGES = (
    "depth_planner",
    "logs",
    "dataset",
    "estimator",
    "relabel",
    *(f"{stage}/{name}" for name in BASELINE_ESTIMATORS for stage in ("estimator", "relabel")),
    "rgb_encoder",
    "embeddings",
    *(f"run/{m}" for m in RUN_METHODS),
)
"""Every stage fingerprinted, upstream first."""
REL_TOL, ABS_TOL = 1e-4, 1e-5
"""Two numbers match when math.isclose(a, b, rel_tol=REL_TOL, abs_tol=ABS_TOL). The same code on the same
machine gives the same numbers bit for bit; torch's AVX2 kernels instead of AVX-512 (another x86 CPU) moved
the float32 stages (relabelling, embeddings, an RLPD run) by up to 5e-6 relative, so 1e-4 absorbs the CPU
while a changed stage moves its sums far more."""
SHOWN_DIFFERENCES = 5
"""Differing numbers a failure message lists."""


def fingerprint_profile() -> BenchmarkProfile:
    """The profile the guard builds every stage on."""
    return get_profile("tiny").with_overrides(**PROFILE_OVERRIDES)


# --- numeric summaries ------------------------------------------------------------------------------------


def array_stats(values: Any) -> dict[str, Any]:
    """Shape, sum, sum of absolute values, min and max of an array (float64); per-column means of a 2-D one
    with at most 64 columns (embeddings, state vectors)."""
    a = np.asarray(values, dtype=np.float64)
    if a.size == 0:
        return {"shape": list(a.shape)}
    stats: dict[str, Any] = {
        "shape": list(a.shape),
        "sum": float(a.sum()),
        "abs_sum": float(np.abs(a).sum()),
        "min": float(a.min()),
        "max": float(a.max()),
    }
    if a.ndim == 2 and a.shape[1] <= 64:
        stats["column_means"] = [float(v) for v in a.mean(axis=0)]
    return stats


def weight_stats(path: Path) -> dict[str, Any]:
    """Per tensor of a safetensors file: its shape, sum and sum of absolute values."""
    with safe_open(str(path), framework="numpy") as handle:
        names = sorted(handle.keys())
        tensors = {name: handle.get_tensor(name).astype(np.float64) for name in names}
    return {
        name: {"shape": list(t.shape), "sum": float(t.sum()), "abs_sum": float(np.abs(t).sum())}
        for name, t in tensors.items()
    }


def _leaf_numbers(obj: Any, field: str, out: dict[str, list[np.ndarray]], text: dict[str, int]) -> None:
    """Every number inside a deserialised ROS message (arrays, byte buffers, nested messages), into
    out[field path] (the items of a sequence share one path, 'transforms[].transform.translation.x'); the
    lengths of its strings into text[field path]."""
    if isinstance(obj, bool | int | float | np.bool_ | np.number):
        out.setdefault(field, []).append(np.asarray([obj], dtype=np.float64))
    elif isinstance(obj, str):
        text[field] = text.get(field, 0) + len(obj)
    elif isinstance(obj, bytes | bytearray | memoryview):
        out.setdefault(field, []).append(np.frombuffer(bytes(obj), dtype=np.uint8).astype(np.float64))
    elif isinstance(obj, np.ndarray) and obj.dtype.kind in "biuf":
        out.setdefault(field, []).append(obj.astype(np.float64).ravel())
    elif isinstance(obj, list | tuple | np.ndarray):
        for item in obj:
            _leaf_numbers(item, f"{field}[]", out, text)
    else:
        for name, value in _message_fields(obj):
            _leaf_numbers(value, f"{field}.{name}" if field else name, out, text)


def _message_fields(obj: Any) -> list[tuple[str, Any]]:
    """(name, value) of each field of a deserialised message object."""
    if is_dataclass(obj):  # rosbags' message classes
        return [(f.name, getattr(obj, f.name)) for f in fields(obj)]
    if isinstance(obj, SimpleNamespace):  # mcap-ros2-support's messages
        return sorted(vars(obj).items())
    if hasattr(obj, "__slots__"):
        return [(name, getattr(obj, name)) for name in obj.__slots__]
    if obj is None:
        return []
    raise TypeError(f"cannot fingerprint a {type(obj).__name__} inside a message")


def log_fingerprint(path: Path) -> dict[str, Any]:
    """Per topic of a recorded log: its message type and count, and per field (header.stamp.sec,
    pose.pose.position.x, data, ...) the sum and the sum of absolute values of its decoded values over
    every message (field by field, so a large field such as a time stamp does not hide a small one)."""
    per_topic: dict[str, dict[str, Any]] = {}
    with open_log(discover_log(path)) as log:
        topics = log.topics()
        values: dict[str, dict[str, list[np.ndarray]]] = {t: {} for t in topics}
        text: dict[str, dict[str, int]] = {t: {} for t in topics}
        for message in log.messages(sorted(topics)):
            _leaf_numbers(message.decode(), "", values[message.topic], text[message.topic])
        for name in sorted(topics):
            per_field = {}
            for field, parts in sorted(values[name].items()):
                flat = np.concatenate(parts)
                per_field[field] = {"values": len(flat), "sum": float(flat.sum()), "abs_sum": float(np.abs(flat).sum())}
            per_topic[name] = {
                "msgtype": topics[name].msgtype,
                "count": topics[name].count,
                "fields": per_field,
                "text_chars": dict(sorted(text[name].items())),
            }
    return per_topic


def dataset_fingerprint(root: Path, with_frames: bool) -> dict[str, Any]:
    """Rows, episodes, fps, feature names and the statistics of every numeric column (and, with `with_frames`,
    of the decoded frames) of a LeRobot dataset, in the facade's row order."""
    ds = LocalDataset(root, check_videos=with_frames)
    columns = ds.columns(ds.column_names)
    fp: dict[str, Any] = {
        "rows": len(ds),
        "episodes": [e.length for e in ds.episodes],
        "fps": ds.fps,
        "features": sorted(ds.features),
        "columns": {name: array_stats(columns[name]) for name in sorted(columns)},
    }
    if with_frames:
        frames = ds.frames(ds.image_keys)
        fp["frames"] = {key: array_stats(frames[key]) for key in sorted(frames)}
    return fp


_DROP = object()
"""What `_numbers_only` leaves out."""


def _numbers_only(value: Any) -> Any:
    """`value` (a JSON-ready result) with its numbers, bools and None kept and everything else dropped."""
    if isinstance(value, Mapping):
        kept = {str(k): _numbers_only(v) for k, v in value.items()}
        return {k: v for k, v in kept.items() if v is not _DROP}
    if isinstance(value, list | tuple):
        kept_items = [_numbers_only(v) for v in value]
        return [v for v in kept_items if v is not _DROP]
    if value is None or isinstance(value, bool | int | float):
        return value
    return _DROP


def run_fingerprint(result: Mapping[str, Any]) -> dict[str, Any]:
    """A Stage-4 run: its learning curve, its test-scene metrics (means and per-episode numbers, trajectories
    summarised) at the end and at each budget fraction, and its offline data size."""

    def scenes(by_scene: Mapping[str, Any]) -> dict[str, Any]:
        out = {}
        for scene, res in sorted(by_scene.items()):
            means = {k: v for k, v in res.items() if k != "episodes"}
            episodes = [
                {
                    **{k: v for k, v in ep.items() if k != "trajectory"},
                    "trajectory": array_stats(ep["trajectory"]) if ep.get("trajectory") else None,
                }
                for ep in res.get("episodes", [])
            ]
            out[scene] = _numbers_only({"means": means, "episodes": episodes})
        return out

    return {
        "offline_transitions": result["offline_transitions"],
        "obs_dim": result["obs_dim"],
        "curve": _numbers_only(result["curve"]),
        "scenes": scenes(result["scenes"]),
        "budget_scenes": [
            {"fraction": b["fraction"], "steps": b["steps"], "scenes": scenes(b["scenes"])}
            for b in result.get("budget_scenes", [])
        ],
    }


# --- building the stages ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class StageFingerprint:
    """One stage as built by `build_fingerprints`."""

    key: dict[str, Any]
    """The stage's cache key (JSON-ready)."""
    where: str
    """The file and function that build the key (where its version is bumped)."""
    fingerprint: dict[str, Any]
    """The numeric summary of the stage's output."""

    @property
    def version(self) -> Any:
        return self.key.get("version")

    def to_dict(self) -> dict[str, Any]:
        return {
            "version": self.version,
            "key_digest": digest(self.key),
            "where": self.where,
            "key": self.key,
            "fingerprint": self.fingerprint,
        }


def where(fn: Callable[..., Any], note: str = "") -> str:
    """'path/to/file.py:Qualified.name' of `fn` (relative to the repository when inside it)."""
    source = Path(inspect.getsourcefile(fn) or "?").resolve()
    with suppress(ValueError):  # outside the repository (an installed package): the absolute path
        source = source.relative_to(REPO_ROOT)
    return f"{source.as_posix()}:{fn.__qualname__}{f' ({note})' if note else ''}"


def _json_ready(key: Mapping[str, Any]) -> dict[str, Any]:
    return json.loads(json.dumps(key, sort_keys=True, default=str))


@contextmanager
def _one_torch_thread() -> Iterator[None]:
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(threads)


def _keys(data: OfflineData, profile: BenchmarkProfile, seed: int) -> dict[str, tuple[dict[str, Any], str]]:
    """Stage name -> (its cache key as the benchmark builds it, where that key is built)."""
    keys = {
        "depth_planner": (data.depth_key, where(depth_planner.stage_key)),
        "logs": (data.logs_key, where(OfflineData.__init__, "logs_key")),
        "dataset": (data.dataset_key(SOURCE), where(OfflineData.dataset_key)),
        "estimator": (data.estimator_key(ESTIMATOR), where(OfflineData.estimator_key)),
        "relabel": (data.relabelled_key(SOURCE, ESTIMATOR), where(OfflineData.relabelled_key)),
        **{
            f"{stage}/{name}": key
            for name in BASELINE_ESTIMATORS
            for stage, key in (
                ("estimator", (data.estimator_key(name), where(OfflineData.estimator_key))),
                ("relabel", (data.relabelled_key(SOURCE, name), where(OfflineData.relabelled_key))),
            )
        },
        "rgb_encoder": (data.colour_key(), where(OfflineData.colour_key)),
        "embeddings": (data.embeddings_key(SOURCE, ESTIMATOR), where(OfflineData.embeddings_key)),
    }
    upstream = data.embeddings_key(SOURCE, ESTIMATOR)
    for method in RUN_METHODS:
        cell = Cell("methods", method, method=method)
        keys[f"run/{method}"] = (run_key(cell, seed, profile, upstream), where(run_key, "RUN_KEY_VERSION"))
    return {name: (_json_ready(key), at) for name, (key, at) in keys.items()}


def stage_keys(profile: BenchmarkProfile | None = None, seed: int = SEED) -> dict[str, tuple[dict[str, Any], str]]:
    """Every stage's key on the guard's profile, without building anything (stage name -> (key, where))."""
    profile = fingerprint_profile() if profile is None else profile
    depth_key = depth_planner.stage_key(profile, seed)
    # Keys need no stage folder: OfflineData's key methods read only the profile and the depth key.
    return _keys(OfflineData(StageStore(Path("unused")), profile, depth_key, Path("unused")), profile, seed)


def build_fingerprints(
    work: Path, profile: BenchmarkProfile | None = None, seed: int = SEED
) -> dict[str, StageFingerprint]:
    """Build every stage of STAGES under `work` with the benchmark's own functions (StageStore, Stage 2,
    OfflineData, RunSpec and run_job, as `run_benchmark` calls them); stage name -> StageFingerprint.

    About 30 CPU-seconds (a few minutes of wall time on a loaded 2-core machine).
    """
    profile = fingerprint_profile() if profile is None else profile
    store = StageStore(Path(work) / "stages")
    fp: dict[str, dict[str, Any]] = {}
    with _one_torch_thread():
        depth_key = depth_planner.stage_key(profile, seed)
        depth_dir, depth_marker = store.run(
            "depth_planner", depth_key, lambda o: depth_planner.train_depth_planner(o, profile, seed)
        )
        fp["depth_planner"] = {
            "curve": _numbers_only(depth_marker["extra"]["curve"]),
            "kept_chunk": depth_marker["extra"]["kept_chunk"],
            "weights": {
                p.relative_to(depth_dir).as_posix(): weight_stats(p) for p in sorted(depth_dir.rglob("*.safetensors"))
            },
        }
        data = OfflineData(store, profile, depth_key, depth_dir)
        logs = data.logs()
        fp["logs"] = {p.name: log_fingerprint(p) for p in sorted(logs.glob("*.mcap"))}
        dataset = data.dataset(SOURCE)
        fp["dataset"] = dataset_fingerprint(dataset / DATASET, with_frames=True)
        fp["estimator"] = weight_stats(data.estimator(ESTIMATOR))
        relabelled = data.relabelled(SOURCE, ESTIMATOR)
        relabel_marker = store.info("relabel", data.relabelled_key(SOURCE, ESTIMATOR))
        fp["relabel"] = {
            **dataset_fingerprint(relabelled / DATASET, with_frames=False),
            "summary": _numbers_only(relabel_marker["extra"]["summary"]),
        }
        for name in BASELINE_ESTIMATORS:
            fp[f"estimator/{name}"] = weight_stats(data.estimator(name))
            baseline = data.relabelled(SOURCE, name)
            marker = store.info("relabel", data.relabelled_key(SOURCE, name))
            fp[f"relabel/{name}"] = {
                **dataset_fingerprint(baseline / DATASET, with_frames=False),
                "summary": _numbers_only(marker["extra"]["summary"]),
            }
        rgb = data.colour_encoder()
        rgb_marker = store.info("rgb_encoder", data.colour_key())
        fp["rgb_encoder"] = {
            "loss_first": rgb_marker["extra"]["loss_first"],
            "loss_last": rgb_marker["extra"]["loss_last"],
            "weights": weight_stats(rgb),
        }
        paths = data.prepare(SOURCE, ESTIMATOR)
        with np.load(paths["embeddings"]) as emb:
            fp["embeddings"] = {name: array_stats(emb[name]) for name in sorted(emb.files)}
        upstream = data.embeddings_key(SOURCE, ESTIMATOR)
        for method in RUN_METHODS:
            spec = RunSpec.build(Cell("methods", method, method=method), seed, profile, paths, upstream)
            run_dir = Path(work) / "runs" / spec.run_id
            done = run_dir / RESULT_FILE
            result = json.loads(done.read_text()) if done.exists() else run_job(spec, str(run_dir))
            fp[f"run/{method}"] = run_fingerprint(result)
    keys = _keys(data, profile, seed)
    return {name: StageFingerprint(keys[name][0], keys[name][1], fp[name]) for name in STAGES}


def record_document(built: Mapping[str, StageFingerprint], profile: BenchmarkProfile) -> dict[str, Any]:
    """The JSON document of RECORD_FILE: format, profile, seed, tolerance, provenance and every stage."""
    prov = current_provenance().to_dict()
    return {
        "format": FORMAT,
        "record_command": RECORD_COMMAND,
        "profile": profile.to_dict(),
        "seed": SEED,
        "tolerance": {"rel": REL_TOL, "abs": ABS_TOL},
        "provenance": prov,
        "stages": {name: built[name].to_dict() for name in STAGES},
    }


# --- comparing -------------------------------------------------------------------------------------------


def flatten(value: Any, prefix: str = "") -> dict[str, Any]:
    """Nested dicts and lists -> {'a/b/0/c': leaf}."""
    if isinstance(value, Mapping):
        out: dict[str, Any] = {}
        for k in sorted(value):
            out.update(flatten(value[k], f"{prefix}/{k}" if prefix else str(k)))
        return out
    if isinstance(value, list | tuple):
        out = {}
        for i, v in enumerate(value):
            out.update(flatten(v, f"{prefix}/{i}" if prefix else str(i)))
        return out if value else {prefix: []}
    return {prefix: value}


def _same(a: Any, b: Any) -> bool:
    numeric = (int, float)
    if isinstance(a, numeric) and isinstance(b, numeric) and not isinstance(a, bool) and not isinstance(b, bool):
        return math.isclose(float(a), float(b), rel_tol=REL_TOL, abs_tol=ABS_TOL)
    return a == b


def differences(recorded: Any, current: Any) -> list[str]:
    """'path: recorded -> now' for every leaf that is missing, new, or differs beyond the tolerance."""
    r, c = flatten(recorded), flatten(current)
    out = []
    for path in sorted(set(r) | set(c)):
        if path not in c:
            out.append(f"{path}: {r[path]!r} -> (missing)")
        elif path not in r:
            out.append(f"{path}: (new) -> {c[path]!r}")
        elif not _same(r[path], c[path]):
            out.append(f"{path}: {r[path]!r} -> {c[path]!r}")
    return out


def _contains(key: Any, sub: Mapping[str, Any]) -> bool:
    """Whether the key dict `sub` appears inside `key` (so `key`'s stage depends on `sub`'s)."""
    if key == sub:
        return True
    if isinstance(key, Mapping):
        return any(_contains(v, sub) for v in key.values())
    if isinstance(key, list):
        return any(_contains(v, sub) for v in key)
    return False


def key_problem(name: str, recorded: Mapping[str, Any], key: Mapping[str, Any], at: str) -> str | None:
    """None when stage `name`'s key (built at `at`) is the one its fingerprint was recorded for; otherwise why
    not and how to re-record."""
    was = recorded.get("stages", {}).get(name)
    if was is None:
        return f"stage {name} has no recorded fingerprint: run `{RECORD_COMMAND}` to record it"
    if digest(key) == was["key_digest"]:
        return None
    version = key.get("version")
    if version != was["version"]:
        why = f"its version changed from {was['version']} to {version} ({at})"
    else:
        why = "its key changed (its config, or the key of a stage it depends on) while its version did not"
    return f"stage {name}'s fingerprint was recorded for another key: {why}; re-record with `{RECORD_COMMAND}`"


def check_stage(name: str, recorded: Mapping[str, Any], current: Mapping[str, Any]) -> str | None:
    """None when stage `name` is as recorded; otherwise what is wrong and what to do.

    `recorded` and `current` are whole documents (record_document); upstream stages are those whose key sits
    inside this stage's key.
    """
    now = current["stages"][name]
    problem = key_problem(name, recorded, now["key"], now["where"])
    if problem is not None:
        return problem
    was = recorded["stages"][name]
    diffs = differences(was["fingerprint"], now["fingerprint"])
    if not diffs:
        return None
    upstream = [
        other
        for other in current["stages"]
        if other != name
        and _contains(now["key"], current["stages"][other]["key"])
        and check_stage(other, recorded, current) is not None
    ]
    lines = [
        f"stage {name}'s output changed but its version did not: bump the version in {now['where']} "
        f"and run `{RECORD_COMMAND}` to re-record."
    ]
    if upstream:
        lines.append(
            f"Stages it depends on changed too ({', '.join(upstream)}): their keys are part of this one's, so "
            "bumping theirs changes this key as well; bump this one's too if this stage's own code changed."
        )
    versions_then = recorded.get("provenance", {}).get("packages")
    versions_now = current.get("provenance", {}).get("packages")
    if versions_then != versions_now:
        lines.append(
            f"Installed packages differ from the record's ({versions_then} -> {versions_now}): if no travdata "
            "code changed, the dependency did; re-record."
        )
    shown = diffs[:SHOWN_DIFFERENCES]
    more = f" (and {len(diffs) - len(shown)} more)" if len(diffs) > len(shown) else ""
    lines.append(f"Differences{more}: " + "; ".join(shown))
    return "\n".join(lines)


def load_record(path: Path = RECORD_FILE) -> dict[str, Any]:
    """The recorded document ({} when there is none yet)."""
    if not Path(path).exists():
        return {}
    return json.loads(Path(path).read_text())


def current_document(work: Path | None = None) -> dict[str, Any]:
    """Build every stage (in `work`, or a temporary folder) and return its document (record_document)."""
    profile = fingerprint_profile()
    if work is not None:
        return record_document(build_fingerprints(work, profile), profile)
    with tempfile.TemporaryDirectory(prefix="travdata-fingerprints-") as tmp:
        return record_document(build_fingerprints(Path(tmp), profile), profile)


def write_record(doc: Mapping[str, Any], path: Path = RECORD_FILE) -> None:
    """Write `doc` to `path` (write-then-rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(doc, indent=1, sort_keys=True) + "\n")
    tmp.replace(path)


def main(argv: list[str] | None = None) -> int:
    """`--record`: rebuild every stage and write RECORD_FILE; `--check`: rebuild and compare with it."""
    parser = argparse.ArgumentParser(prog="python -m travdata.eval.benchmark.fingerprint", description=__doc__)
    mode = parser.add_mutually_exclusive_group(required=True)
    mode.add_argument("--record", action="store_true", help="rebuild every stage and write the record")
    mode.add_argument("--check", action="store_true", help="rebuild every stage and compare with the record")
    parser.add_argument("--file", type=Path, default=RECORD_FILE, help=f"record file (default {RECORD_FILE})")
    parser.add_argument("--work", type=Path, default=None, help="keep the built stages here (default: a temp dir)")
    args = parser.parse_args(argv)
    doc = current_document(args.work)
    if args.record:
        write_record(doc, args.file)
        print(f"recorded {len(doc['stages'])} stages to {args.file}")
        return 0
    recorded = load_record(args.file)
    problems = [p for p in (check_stage(name, recorded, doc) for name in STAGES) if p]
    for problem in problems:
        print(problem, end="\n\n")
    print(f"{len(STAGES) - len(problems)} of {len(STAGES)} stages as recorded")
    return 1 if problems else 0


__all__ = [
    "RECORD_COMMAND",
    "RECORD_FILE",
    "STAGES",
    "StageFingerprint",
    "array_stats",
    "build_fingerprints",
    "check_stage",
    "current_document",
    "dataset_fingerprint",
    "differences",
    "fingerprint_profile",
    "key_problem",
    "load_record",
    "log_fingerprint",
    "record_document",
    "run_fingerprint",
    "stage_keys",
    "weight_stats",
    "write_record",
]

if __name__ == "__main__":
    sys.exit(main())
