"""Keep the paper-profile reruns' finished run records in the repository, so a later session resumes them.

A paper-profile study takes longer than one working session, and a session's machine keeps nothing but the
repository. `save` copies each finished run's result.json from OUT/runs/ to bench/paper_runs/records/ (gzipped,
about 200 kB of per-goal episodes each: the evidence behind the README's paper tables) with the code commit it was
produced at; `restore` puts them back into a fresh OUT/runs/ so `travdata benchmark methods` reuses them instead of
training again (run ids are digests of the run's configuration, so only an identical run matches).

Records are restored only while travdata's code (travdata/ and pyproject.toml) is what it was at the records'
commit: a record is the output of that code, and mixing it with runs of changed code would compare two programs.
(A static import walk from the benchmark runner, lazy imports included, reaches every module of travdata/, so
nothing narrower would do; cli/ only builds the run configurations, whose digests are the run ids, and tests,
bench and docs are free to change.)
`save` also records checksums of what the runs read from the stages (Stage 2's weights, the embeddings, the
relabelled columns); a session whose rebuilt stages differ is refused, since its runs would learn from other data.

Once the repository's travdata moves on, a rerun clone pins its code to the records' commit with `pin` (it checks
out travdata/ and pyproject.toml as they were there: the reruns go on measuring that one program, and the README
says which commit its paper tables come from). `restore` refuses, with that hint, while the code differs, so a
rerun never silently starts again under other code.

Usage: python bench/paper_records.py save OUT | restore OUT | pin
"""

from __future__ import annotations

import gzip
import hashlib
import json
import os
import pickle
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parent.parent
RECORDS = ROOT / "bench" / "paper_runs"
MANIFEST = RECORDS / "manifest.json"
CODE_PATHS = ("travdata", "pyproject.toml")


def git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, check=True, capture_output=True, text=True).stdout.strip()


def code_unchanged_since(commit: str) -> bool:
    """True when travdata's code at HEAD (and in the work tree) is the code of `commit`."""
    return subprocess.run(["git", "diff", "--quiet", commit, "--", *CODE_PATHS], cwd=ROOT).returncode == 0


def stage_checksums(out: Path) -> dict[str, str]:
    """sha256 of what the runs read from each finished stage folder, by folder name: Stage 2's weights
    (safetensors), the embeddings' arrays and the relabelled datasets' columns (array bytes, not file bytes, so
    zip and parquet metadata do not count)."""
    sums = {}
    stages = out / "stages"
    for folder in sorted(stages.glob("depth_planner-*")):
        h = hashlib.sha256()
        for f in sorted(folder.rglob("*.safetensors")):
            h.update(f.relative_to(folder).as_posix().encode() + f.read_bytes())
        sums[folder.name] = h.hexdigest()
    for folder in sorted(stages.glob("embeddings-*")):
        h = hashlib.sha256()
        with np.load(folder / "embeddings.npz") as arrays:
            for key in sorted(arrays.files):
                h.update(key.encode() + np.ascontiguousarray(arrays[key]).tobytes())
        sums[folder.name] = h.hexdigest()
    for folder in sorted(stages.glob("relabel-*")):
        h = hashlib.sha256()
        for f in sorted((folder / "dataset" / "data").rglob("*.parquet")):
            table = pq.read_table(f)
            for name in sorted(table.column_names):
                h.update(name.encode() + pickle.dumps(table.column(name).to_pylist()))
        sums[folder.name] = h.hexdigest()
    return sums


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


def load_manifest() -> dict:
    return json.loads(MANIFEST.read_text()) if MANIFEST.exists() else {}


def save(out: Path) -> None:
    manifest = load_manifest()
    commit = manifest.get("code_commit") or git("rev-parse", "HEAD")
    if not code_unchanged_since(commit):
        sys.exit(f"paper_records: travdata's code changed since the records' commit {commit[:10]}; not saving")
    sums = stage_checksums(out)
    known = manifest.get("stages", {})
    differ = sorted(name for name in sums.keys() & known.keys() if sums[name] != known[name])
    if differ:
        sys.exit(
            f"paper_records: {out}/stages holds {', '.join(differ)} unlike the records' (rebuilt differently; records "
            f"made on {manifest.get('cpu', 'unknown')}, this is {cpu_model()}); not saving"
        )
    (RECORDS / "records").mkdir(parents=True, exist_ok=True)
    saved = []
    for result in sorted((out / "runs").glob("*/result.json")):
        target = RECORDS / "records" / f"{result.parent.name}.json.gz"
        if not target.exists():
            # Re-serialised compactly and gzipped (600 kB -> about 200 kB); the document is unchanged.
            tmp = target.with_name(f"{target.name}.{os.getpid()}.tmp")
            text = json.dumps(json.loads(result.read_text()), separators=(",", ":"))
            tmp.write_bytes(gzip.compress(text.encode(), mtime=0))
            tmp.replace(target)
            saved.append(result.parent.name)
    manifest.update(code_commit=commit, stages={**sums, **known}, cpu=manifest.get("cpu") or cpu_model())
    manifest["runs"] = sorted(p.name.removesuffix(".json.gz") for p in (RECORDS / "records").glob("*.json.gz"))
    # Written aside, then renamed: the reruns' periodic save and a save by hand may overlap.
    tmp = MANIFEST.with_name(f"{MANIFEST.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(manifest, indent=1) + "\n")
    tmp.replace(MANIFEST)
    print(f"paper_records: {len(saved)} new, {len(manifest['runs'])} in all (code {commit[:10]})")
    for name in saved:
        print(f"  + {name}")


def restore(out: Path) -> None:
    manifest = load_manifest()
    if not manifest.get("runs"):
        print("paper_records: no records to restore")
        return
    commit = manifest["code_commit"]
    if not code_unchanged_since(commit):
        sys.exit(
            f"paper_records: travdata's code differs from the records' commit {commit[:10]}; records not restored. "
            "In a clone kept for the reruns run `python bench/paper_records.py pin` (checks out "
            f"{', '.join(CODE_PATHS)} at that commit), or move bench/paper_runs/records aside to start the reruns "
            "over under this code"
        )
    restored = 0
    for name in manifest["runs"]:
        target = out / "runs" / name / "result.json"
        if not target.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            target.write_bytes(gzip.decompress((RECORDS / "records" / f"{name}.json.gz").read_bytes()))
            restored += 1
    print(f"paper_records: {restored} run records restored into {out}/runs (code {commit[:10]})")


def pin() -> None:
    """Check out travdata's code (CODE_PATHS) at the records' commit in this work tree; refuses over uncommitted
    changes to those paths, which the checkout would overwrite."""
    commit = load_manifest().get("code_commit")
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


if __name__ == "__main__":
    if len(sys.argv) == 2 and sys.argv[1] == "pin":
        pin()
    elif len(sys.argv) == 3 and sys.argv[1] in ("save", "restore"):
        {"save": save, "restore": restore}[sys.argv[1]](Path(sys.argv[2]))
    else:
        sys.exit(__doc__.strip().splitlines()[-1])
