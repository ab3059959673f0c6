"""bench/paper_records.py: the paper reruns' run records survive a session only if saving and restoring them is
exact and refuses records of other code or other stages."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from helpers.bench_script import load_bench_script


@pytest.fixture
def records(tmp_path, monkeypatch):
    """The module with its repository root at a fresh git repo holding a travdata/ file and one commit."""
    module = load_bench_script("paper_records")
    root = tmp_path / "repo"
    (root / "travdata").mkdir(parents=True)
    (root / "travdata" / "code.py").write_text("X = 1\n")
    (root / "pyproject.toml").write_text("[project]\n")
    git = ["git", "-C", str(root), "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "add", "."], check=True)
    subprocess.run([*git, "commit", "-qm", "code"], check=True)
    monkeypatch.setattr(module, "ROOT", root)
    monkeypatch.setattr(module, "RECORDS", root / "bench" / "paper_runs")
    monkeypatch.setattr(module, "MANIFEST", root / "bench" / "paper_runs" / "manifest.json")
    return module, root


def _out_with_run(out: Path, name: str, doc: dict) -> None:
    (out / "runs" / name).mkdir(parents=True)
    (out / "runs" / name / "result.json").write_text(json.dumps(doc))
    (out / "runs" / "unfinished-run").mkdir(exist_ok=True)  # no result.json: not a record


def test_a_saved_record_restores_to_the_same_document(records, tmp_path):
    module, root = records
    doc = {"run_id": "rlpd-s0-abc", "scenes": {"dense": {"speed_m_s": 0.4123456789012345}}, "curve": [1, 2.5]}
    _out_with_run(tmp_path / "out", "rlpd-s0-abc", doc)
    module.save(tmp_path / "out")
    manifest = json.loads(module.MANIFEST.read_text())
    head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True).stdout
    assert manifest["runs"] == ["rlpd-s0-abc"] and manifest["code_commit"] == head.strip()

    module.restore(tmp_path / "fresh")
    assert json.loads((tmp_path / "fresh" / "runs" / "rlpd-s0-abc" / "result.json").read_text()) == doc
    assert not (tmp_path / "fresh" / "runs" / "unfinished-run").exists()


def test_records_of_other_code_are_neither_restored_nor_added_to(records, tmp_path):
    module, root = records
    _out_with_run(tmp_path / "out", "run-a", {"a": 1})
    module.save(tmp_path / "out")
    (root / "travdata" / "code.py").write_text("X = 2\n")  # the benchmark's code changes (uncommitted too)

    with pytest.raises(SystemExit, match="not restored"):
        module.restore(tmp_path / "fresh")
    assert not (tmp_path / "fresh" / "runs").exists()
    _out_with_run(tmp_path / "out2", "run-b", {"b": 1})
    with pytest.raises(SystemExit, match="code changed"):
        module.save(tmp_path / "out2")
    assert json.loads(module.MANIFEST.read_text())["runs"] == ["run-a"]


def test_a_save_beside_differently_rebuilt_stages_is_refused(records, tmp_path):
    module, _ = records
    out = tmp_path / "out"
    _out_with_run(out, "run-a", {"a": 1})
    emb = out / "stages" / "embeddings-0123"
    emb.mkdir(parents=True)
    np.savez(emb / "embeddings.npz", depth=np.arange(6, dtype=np.float32))
    module.save(out)
    assert "embeddings-0123" in json.loads(module.MANIFEST.read_text())["stages"]

    np.savez(emb / "embeddings.npz", depth=np.arange(6, dtype=np.float32) + 1e-6)  # the same stage, other numbers
    _out_with_run(out, "run-b", {"b": 1})
    with pytest.raises(SystemExit, match="embeddings-0123"):
        module.save(out)
    assert json.loads(module.MANIFEST.read_text())["runs"] == ["run-a"]


def test_restore_refuses_other_code_and_pin_brings_back_the_records_code(records, tmp_path):
    module, root = records
    _out_with_run(tmp_path / "out", "run-a", {"a": 1})
    module.save(tmp_path / "out")
    git = ["git", "-C", str(root), "-c", "user.name=t", "-c", "user.email=t@t"]
    # The repository moves on: a module changes and one is added, both committed.
    (root / "travdata" / "code.py").write_text("X = 2\n")
    (root / "travdata" / "new.py").write_text("Y = 1\n")
    subprocess.run([*git, "add", "."], check=True)
    subprocess.run([*git, "commit", "-qm", "later code"], check=True)

    with pytest.raises(SystemExit, match=r"paper_records\.py pin"):
        module.restore(tmp_path / "fresh")
    assert not (tmp_path / "fresh" / "runs").exists()

    (root / "travdata" / "scratch.py").write_text("")  # an untracked file would survive the checkout: refused
    with pytest.raises(SystemExit, match="untracked"):
        module.pin()
    (root / "travdata" / "scratch.py").unlink()
    module.pin()
    assert (root / "travdata" / "code.py").read_text() == "X = 1\n"
    assert not (root / "travdata" / "new.py").exists()
    module.restore(tmp_path / "fresh")
    assert json.loads((tmp_path / "fresh" / "runs" / "run-a" / "result.json").read_text()) == {"a": 1}
