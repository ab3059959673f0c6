"""Keep the paper-profile reruns' finished run records in the repository, so a later session resumes them.

A paper-profile study takes longer than one working session, and a session's machine keeps nothing but the
repository. `save` copies each finished run's result.json from OUT/runs/ to bench/paper_runs/records/ (a few
hundred kB of per-goal episodes each: the evidence behind the README's paper tables) with the code commit it was
produced at; `restore` puts them back into a fresh OUT/runs/ so `travdata benchmark methods` reuses them instead
of training again (run ids are digests of the run's configuration, so only an identical run matches).

Records are restored only while travdata's code (travdata/ and pyproject.toml) is what it was at the records'
commit: a record is the output of that code, and mixing it with runs of changed code would compare two programs.
(A static import walk from the benchmark runner, lazy imports included, reaches every module of travdata/, so
nothing narrower would do; cli/ only builds the run configurations, whose digests are the run ids, and tests,
bench and docs are free to change.)
`save` also records a checksum of Stage 2's weights; a session whose rebuilt Stage 2 differs is refused, since its
runs would learn from another depth planner's demonstrations.

Usage: python bench/paper_records.py save OUT | restore OUT
"""

from __future__ import annotations

import hashlib
import json
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RECORDS = ROOT / "bench" / "paper_runs"
MANIFEST = RECORDS / "manifest.json"
CODE_PATHS = ("travdata", "pyproject.toml")


def git(*args: str) -> str:
    return subprocess.run(["git", *args], cwd=ROOT, check=True, capture_output=True, text=True).stdout.strip()


def code_unchanged_since(commit: str) -> bool:
    """True when travdata's code at HEAD (and in the work tree) is the code of `commit`."""
    return subprocess.run(["git", "diff", "--quiet", commit, "--", *CODE_PATHS], cwd=ROOT).returncode == 0


def stage2_checksum(out: Path) -> str | None:
    """sha256 over the Stage-2 depth planner folders' weight files (None before Stage 2 has run)."""
    files = sorted(p for d in (out / "stages").glob("depth_planner-*") for p in d.rglob("*.safetensors"))
    if not files:
        return None
    h = hashlib.sha256()
    for p in files:
        h.update(p.relative_to(out / "stages").as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()


def load_manifest() -> dict:
    return json.loads(MANIFEST.read_text()) if MANIFEST.exists() else {}


def save(out: Path) -> None:
    manifest = load_manifest()
    commit = manifest.get("code_commit") or git("rev-parse", "HEAD")
    if not code_unchanged_since(commit):
        sys.exit(f"paper_records: travdata's code changed since the records' commit {commit[:10]}; not saving")
    checksum = stage2_checksum(out)
    if manifest.get("stage2_sha256") and checksum and checksum != manifest["stage2_sha256"]:
        sys.exit(f"paper_records: {out}/stages holds a Stage 2 unlike the records' one; not saving")
    (RECORDS / "records").mkdir(parents=True, exist_ok=True)
    saved = []
    for result in sorted((out / "runs").glob("*/result.json")):
        target = RECORDS / "records" / f"{result.parent.name}.json"
        if not target.exists():
            # Re-serialised compactly; the document is unchanged.
            tmp = target.with_suffix(".tmp")
            tmp.write_text(json.dumps(json.loads(result.read_text()), separators=(",", ":")))
            tmp.replace(target)
            saved.append(result.parent.name)
    manifest.update(code_commit=commit, stage2_sha256=manifest.get("stage2_sha256") or checksum)
    manifest["runs"] = sorted(p.stem for p in (RECORDS / "records").glob("*.json"))
    MANIFEST.write_text(json.dumps(manifest, indent=1) + "\n")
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
        print(f"paper_records: code changed since the records' commit {commit[:10]}; records not restored")
        return
    restored = 0
    for name in manifest["runs"]:
        target = out / "runs" / name / "result.json"
        if not target.exists():
            target.parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(RECORDS / "records" / f"{name}.json", target)
            restored += 1
    print(f"paper_records: {restored} run records restored into {out}/runs (code {commit[:10]})")


if __name__ == "__main__":
    if len(sys.argv) != 3 or sys.argv[1] not in ("save", "restore"):
        sys.exit(__doc__.strip().splitlines()[-1])
    {"save": save, "restore": restore}[sys.argv[1]](Path(sys.argv[2]))
