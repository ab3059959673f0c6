"""Keep the paper-profile reruns' finished run records in the repository, so a later session resumes them.

A paper-profile study takes longer than one working session, and a session's machine keeps nothing but the
repository. `save` copies each finished run's result.json from OUT/runs/ into a *record set* under
bench/paper_runs/ (gzipped, about 200 kB of per-goal episodes each: the evidence behind the README's paper tables),
with the code commit it was produced at, and each finished study's report (OUT/<study>/report.md and its
results.json less the runs, which the records hold); `restore` puts a set's records back into a fresh OUT/runs/ so
`travdata benchmark methods` reuses them instead of training again (run ids are digests of the run's
configuration, so only an identical run matches).

One record set per environment: the CPU model and the installed versions of the packages results.json names
(torch, mujoco, numpy, ...). Stages 2-3 rebuilt on another CPU (float32 kernels differ between AVX2 and AVX-512)
or under another MuJoCo are other data (measured: Stage 2's first evaluation return was -99.7 on the Intel Xeon
under MuJoCo 4.0.1, -228.5 on an AMD EPYC under 4.0.1 and -25.5 there under 4.2.0), and an arm trained on them
must not be paired with arms trained on the first. So `restore` restores only the set of this environment, `save`
adds to it (or starts a new set), and each study is reported from the one set that holds all its runs.
`save` also records the checksums of what the runs read from the stages (Stage 2's weights, the embeddings, the
relabelled columns; see `stage_checksums`) and the environment's `pip freeze`; a save beside rebuilt stages
that differ from the set's is refused.

Records are restored only while travdata's code (travdata/ and pyproject.toml) is what it was at the records'
commit: a record is the output of that code, and mixing it with runs of changed code would compare two programs.
(A static import walk from the benchmark runner, lazy imports included, reaches every module of travdata/, so
nothing narrower would do; cli/ only builds the run configurations, whose digests are the run ids, and tests,
bench and docs are free to change.) Once the repository's travdata moves on, a rerun clone pins its code to the
records' commit with `pin`; it also installs the package versions of the largest set made on this CPU, so a
session whose fresh setup resolved newer packages can still add to that set. `restore` refuses, with that hint,
while the code differs, so a rerun never silently starts again under other code.

Usage: python bench/paper_records.py save OUT | restore OUT | pin | sets | done STUDY
"""

from __future__ import annotations

import gzip
import hashlib
import json
import os
import pickle
import re
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from safetensors.numpy import load_file as load_safetensors

ROOT = Path(__file__).resolve().parent.parent
RECORDS = ROOT / "bench" / "paper_runs"
CODE_PATHS = ("travdata", "pyproject.toml")
STUDIES = ("methods", "estimator", "inputs", "data")
UNPINNED = ("travdata", "python")
"""Entries of an environment's versions that `pin` cannot install (travdata is the pinned code itself)."""


def git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, check=True, capture_output=True, text=True).stdout.strip()


def code_unchanged_since(commit: str) -> bool:
    """True when travdata's code at HEAD (and in the work tree) is the code of `commit`."""
    return subprocess.run(["git", "diff", "--quiet", commit, "--", *CODE_PATHS], cwd=ROOT).returncode == 0


def stage_checksums(out: Path) -> dict[str, str]:
    """sha256 of what the runs read from each finished stage folder, keyed by what was hashed: the tensors of each
    of Stage 2's safetensors files (`depth_planner-<key>/depth_encoder.safetensors`, `.../planner/model.safetensors`),
    the embeddings' arrays (`embeddings-<key>`) and the relabelled datasets' columns (`relabel-<key>`). Values, not
    file bytes: safetensors writes a file's metadata in an order that changes from process to process (measured
    with safetensors 0.8.0: the encoder's two metadata keys came out in either order, and a tiny-profile Stage 2
    built twice had equal tensors but other encoder-file bytes), and zip and parquet metadata do not count either.
    Folders still being built (`.partial`, `.resume`) are skipped."""
    sums = {}
    stages = out / "stages"
    for folder in _finished(stages, "depth_planner-*"):
        for f in sorted(folder.rglob("*.safetensors")):
            h = hashlib.sha256()
            for name, array in sorted(load_safetensors(str(f)).items()):
                h.update(f"{name} {array.dtype} {array.shape}".encode() + np.ascontiguousarray(array).tobytes())
            sums[f"{folder.name}/{f.relative_to(folder).as_posix()}"] = h.hexdigest()
    for folder in _finished(stages, "embeddings-*"):
        h = hashlib.sha256()
        with np.load(folder / "embeddings.npz") as arrays:
            for key in sorted(arrays.files):
                h.update(key.encode() + np.ascontiguousarray(arrays[key]).tobytes())
        sums[folder.name] = h.hexdigest()
    for folder in _finished(stages, "relabel-*"):
        h = hashlib.sha256()
        for f in sorted((folder / "dataset" / "data").rglob("*.parquet")):
            table = pq.read_table(f)
            for name in sorted(table.column_names):
                h.update(name.encode() + pickle.dumps(table.column(name).to_pylist()))
        sums[folder.name] = h.hexdigest()
    return sums


def _finished(stages: Path, pattern: str) -> list[Path]:
    """Stage folders matching `pattern` that their stage has renamed into place (not `<name>.partial` or
    `<name>.resume`, which a periodic save can meet while a stage is being built)."""
    return [f for f in sorted(stages.glob(pattern)) if f.is_dir() and "." not in f.name]


def comparable(name: str) -> bool:
    """Whether a manifest's stage entry is compared with a rebuilt stage: not the whole-folder byte hashes of
    Stage 2 (`depth_planner-<key>`, no file part) that manifests written before the per-file tensor hashes hold."""
    return not (name.startswith("depth_planner-") and "/" not in name)


def cpu_model() -> str:
    """This machine's CPU model (/proc/cpuinfo): torch's float32 kernels differ between CPU families (AVX2 or
    AVX-512), so stages rebuilt on another CPU need not match the records' checksums."""
    try:
        lines = Path("/proc/cpuinfo").read_text().splitlines()
    except OSError:
        return "unknown"
    model = next((line.split(":", 1)[1].strip() for line in lines if line.startswith("model name")), "unknown")
    flags = next((line.split(":", 1)[1].split() for line in lines if line.startswith("flags")), [])
    return f"{model}, {'AVX-512' if 'avx512f' in flags else 'no AVX-512'}"


def current_environment() -> dict:
    """{"cpu": ..., "versions": {...}}: what decides whether rebuilt stages match (results.json's versions)."""
    from travdata.eval.benchmark.runner import package_versions

    return {"cpu": cpu_model(), "versions": package_versions()}


def pip_freeze() -> str:
    """The venv's installed packages (travdata itself, installed editable, left out)."""
    return subprocess.run([sys.executable, "-m", "pip", "freeze", "--exclude-editable"], check=True,
                          capture_output=True, text=True).stdout


def install_versions(pins: list[str]) -> None:
    subprocess.run([sys.executable, "-m", "pip", "install", "-q", *pins], check=True)


@dataclass(frozen=True)
class RecordSet:
    """One folder of bench/paper_runs/: the records made in one environment, with its manifest."""

    folder: Path
    manifest: dict

    @property
    def name(self) -> str:
        return self.folder.name

    @property
    def environment(self) -> dict:
        return self.manifest.get("environment", {})

    @property
    def runs(self) -> list[str]:
        return self.manifest.get("runs", [])

    @property
    def finished_studies(self) -> list[str]:
        """The studies whose report `save` kept in this set (studies/<study>/report.md)."""
        return [study for study in STUDIES if (self.folder / "studies" / study / "report.md").exists()]

    def describe(self) -> str:
        env = self.environment
        versions = env.get("versions", {})
        return (f"{self.name}: {len(self.runs)} runs, code {self.manifest.get('code_commit', '?')[:10]}, "
                f"{env.get('cpu', '?')}, torch {versions.get('torch', '?')}, mujoco {versions.get('mujoco', '?')}")


def set_name(environment: dict) -> str:
    """A readable, stable folder name: the CPU model's words and a digest of the whole environment."""
    cpu = re.sub(r"[^a-z0-9]+", "-", environment["cpu"].lower().replace("(r)", "")).strip("-")
    digest = hashlib.sha256(json.dumps(environment, sort_keys=True).encode()).hexdigest()[:8]
    return f"{cpu}-{digest}"


def record_sets() -> list[RecordSet]:
    return [RecordSet(m.parent, json.loads(m.read_text())) for m in sorted(RECORDS.glob("*/manifest.json"))]


def set_for(environment: dict) -> RecordSet | None:
    """The set made in exactly this environment, if any."""
    return next((s for s in record_sets() if s.environment == environment), None)


def _code_commit() -> str | None:
    """The one commit every set was made at (None without sets); several would be several programs."""
    commits = {s.manifest["code_commit"] for s in record_sets()}
    if len(commits) > 1:
        sys.exit(f"paper_records: record sets made at several commits ({', '.join(sorted(commits))}); "
                 "a rerun measures one program")
    return next(iter(commits), None)


def _write_atomically(path: Path, data: bytes) -> None:
    # Written aside, then renamed: the reruns' periodic save and a save by hand may overlap.
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    tmp.replace(path)


def _study_summary(results: dict) -> dict:
    """results.json less its runs' episodes (the records hold those): each run keeps its id and spec."""
    return {**results, "runs": [{"run_id": r["run_id"], "spec": r["spec"]} for r in results["runs"]]}


def _save_studies(out: Path, folder: Path, runs: set[str]) -> list[str]:
    """Copy each finished study's report.md and summarised results.json (OUT/<study>/) into the set, if the set's
    records (`runs`) hold every run of it: a report over runs of another set (an OUT reused across machines) is
    not this set's."""
    saved = []
    for study in STUDIES:
        report, results = out / study / "report.md", out / study / "results.json"
        if not (report.exists() and results.exists()):
            continue
        summary_doc = _study_summary(json.loads(results.read_text()))
        foreign = [r["run_id"] for r in summary_doc["runs"] if r["run_id"] not in runs]
        if foreign:
            print(f"paper_records: {out}/{study} not kept: {len(foreign)} of its runs are not in set {folder.name} "
                  f"(e.g. {foreign[0]})")
            continue
        target = folder / "studies" / study
        target.mkdir(parents=True, exist_ok=True)
        summary = json.dumps(summary_doc, separators=(",", ":"))
        _write_atomically(target / "results.json.gz", gzip.compress(summary.encode(), mtime=0))
        _write_atomically(target / "report.md", report.read_bytes())
        saved.append(study)
    return saved


def save(out: Path) -> None:
    environment = current_environment()
    found = set_for(environment)
    folder = found.folder if found else RECORDS / set_name(environment)
    manifest = dict(found.manifest) if found else {}
    commit = manifest.get("code_commit") or _code_commit() or git("rev-parse", "HEAD")
    if not code_unchanged_since(commit):
        sys.exit(f"paper_records: travdata's code changed since the records' commit {commit[:10]}; not saving")
    sums = stage_checksums(out)
    known = manifest.get("stages", {})
    differ = sorted(name for name in sums.keys() & known.keys() if comparable(name) and sums[name] != known[name])
    if differ:
        sys.exit(
            f"paper_records: {out}/stages holds {', '.join(differ)} unlike the records of set {folder.name} "
            "(rebuilt differently in the same environment: not reproducible); not saving"
        )
    (folder / "records").mkdir(parents=True, exist_ok=True)
    saved = []
    for result in sorted((out / "runs").glob("*/result.json")):
        target = folder / "records" / f"{result.parent.name}.json.gz"
        if not target.exists():
            # Re-serialised compactly and gzipped (600 kB -> about 200 kB); the document is unchanged.
            text = json.dumps(json.loads(result.read_text()), separators=(",", ":"))
            _write_atomically(target, gzip.compress(text.encode(), mtime=0))
            saved.append(result.parent.name)
    manifest["runs"] = sorted(p.name.removesuffix(".json.gz") for p in (folder / "records").glob("*.json.gz"))
    studies = _save_studies(out, folder, set(manifest["runs"]))
    if not (folder / "requirements.txt").exists():
        _write_atomically(folder / "requirements.txt", pip_freeze().encode())
    manifest.update(code_commit=commit, environment=environment, stages={**sums, **known})
    _write_atomically(folder / "manifest.json", (json.dumps(manifest, indent=1) + "\n").encode())
    print(f"paper_records: {len(saved)} new, {len(manifest['runs'])} in set {folder.name} (code {commit[:10]})"
          + (f"; studies {', '.join(studies)}" if studies else ""))
    for name in saved:
        print(f"  + {name}")


def restore(out: Path) -> None:
    sets = record_sets()
    if not any(s.runs for s in sets):
        print("paper_records: no records to restore")
        return
    commit = _code_commit()
    if not code_unchanged_since(commit):
        sys.exit(
            f"paper_records: travdata's code differs from the records' commit {commit[:10]}; records not restored. "
            "In a clone kept for the reruns run `python bench/paper_records.py pin` (checks out "
            f"{', '.join(CODE_PATHS)} at that commit), or move bench/paper_runs/ aside to start the reruns "
            "over under this code"
        )
    found = set_for(current_environment())
    if found is None:
        listed = "; ".join(s.describe() for s in sets)
        print(f"paper_records: no record set made in this environment ({cpu_model()}); nothing restored, the "
              f"runs start over and `save` starts a new set. Sets: {listed}")
        return
    restored = 0
    for name in found.runs:
        target = out / "runs" / name / "result.json"
        if not target.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(gzip.decompress((found.folder / "records" / f"{name}.json.gz").read_bytes()))
            restored += 1
    print(f"paper_records: {restored} run records of set {found.name} restored into {out}/runs (code {commit[:10]})")


def pin() -> None:
    """Check out travdata's code (CODE_PATHS) at the records' commit in this work tree, then install the package
    versions of the largest set made on this CPU; refuses over uncommitted changes to CODE_PATHS, which the
    checkout would overwrite."""
    commit = _code_commit()
    if not commit:
        sys.exit("paper_records: no records, nothing to pin to")
    dirty = git("status", "--porcelain", "--untracked-files=all", "--", *CODE_PATHS)
    if dirty:
        sys.exit(f"paper_records: uncommitted or untracked files under {', '.join(CODE_PATHS)}; not pinning:\n{dirty}")
    git("checkout", commit, "--", *CODE_PATHS)
    # Modules added after the commit would still be importable: the pinned tree must be the commit's exactly.
    # They are committed at HEAD, so removing them from the work tree loses nothing.
    for name in git("diff", "--name-only", "--diff-filter=A", commit, "HEAD", "--", *CODE_PATHS).split():
        git("rm", "-q", "--", name)
    if not code_unchanged_since(commit):
        sys.exit(f"paper_records: {', '.join(CODE_PATHS)} still differ from {commit[:10]} after the checkout")
    print(f"paper_records: {', '.join(CODE_PATHS)} pinned to {commit[:10]} (git status shows them modified)")
    here = current_environment()
    same_cpu = [s for s in record_sets() if s.environment.get("cpu") == here["cpu"]]
    if not same_cpu:
        print(f"paper_records: no record set was made on this CPU ({here['cpu']}); packages left as installed")
        return
    target = max(same_cpu, key=lambda s: len(s.runs))
    wanted = {k: v for k, v in target.environment["versions"].items() if k not in UNPINNED}
    pins = [f"{name}=={version}" for name, version in wanted.items() if here["versions"].get(name) != version]
    if pins:
        install_versions(pins)
        print(f"paper_records: installed {', '.join(pins)} (the versions of set {target.name})")
    if current_environment() != target.environment:
        print(f"paper_records: this environment still differs from set {target.name}'s (Python or travdata's "
              "version); its runs will start a new set")


def list_sets() -> None:
    for record_set in record_sets():
        saved = record_set.finished_studies
        print(record_set.describe() + (f"; studies {', '.join(saved)}" if saved else ""))


def study_done(study: str) -> None:
    """Exit 0 (printing the set) when some set holds `study`'s finished report, else 1: the reruns skip a study
    that one environment has finished rather than run all of it again in another."""
    holders = [s.name for s in record_sets() if study in s.finished_studies]
    if holders:
        print(f"paper_records: study {study} is finished in set {', '.join(holders)}")
    sys.exit(0 if holders else 1)


if __name__ == "__main__":
    if len(sys.argv) == 2 and sys.argv[1] in ("pin", "sets"):
        {"pin": pin, "sets": list_sets}[sys.argv[1]]()
    elif len(sys.argv) == 3 and sys.argv[1] in ("save", "restore"):
        {"save": save, "restore": restore}[sys.argv[1]](Path(sys.argv[2]))
    elif len(sys.argv) == 3 and sys.argv[1] == "done":
        study_done(sys.argv[2])
    else:
        sys.exit(__doc__.strip().splitlines()[-1])
