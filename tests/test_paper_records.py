"""bench/paper_records.py: the paper reruns' run records survive a session only if saving and restoring them is
exact, keeps each environment's records apart, and refuses records of other code or other stages."""

from __future__ import annotations

import gzip
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest
from helpers.bench_script import load_bench_script

XEON = {"cpu": "Xeon, AVX-512", "versions": {"torch": "2.11.0", "mujoco": "4.0.1", "python": "3.12.1"}}
EPYC = {"cpu": "EPYC, no AVX-512", "versions": {"torch": "2.11.0", "mujoco": "4.2.0", "python": "3.12.1"}}


@pytest.fixture
def records(tmp_path, monkeypatch):
    """The module with its repository root at a fresh git repo holding a travdata/ file and one commit, in the
    environment `module.environment_now[0]` (tests switch machines by replacing it), with pip stubbed out."""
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
    module.environment_now = [XEON]
    module.installed = []
    monkeypatch.setattr(module, "current_environment", lambda: json.loads(json.dumps(module.environment_now[0])))
    monkeypatch.setattr(module, "cpu_model", lambda: module.environment_now[0]["cpu"])
    monkeypatch.setattr(module, "pip_freeze", lambda: "torch==2.11.0\n")
    monkeypatch.setattr(module, "install_versions", module.installed.extend)
    return module, root


def _out_with_run(out: Path, name: str, doc: dict) -> None:
    (out / "runs" / name).mkdir(parents=True)
    (out / "runs" / name / "result.json").write_text(json.dumps(doc))
    (out / "runs" / "unfinished-run").mkdir(exist_ok=True)  # no result.json: not a record


def _manifest(module, environment: dict) -> dict:
    return json.loads((module.RECORDS / module.set_name(environment) / "manifest.json").read_text())


def test_a_saved_record_restores_to_the_same_document(records, tmp_path):
    module, root = records
    doc = {"run_id": "rlpd-s0-abc", "scenes": {"dense": {"speed_m_s": 0.4123456789012345}}, "curve": [1, 2.5]}
    _out_with_run(tmp_path / "out", "rlpd-s0-abc", doc)
    module.save(tmp_path / "out")
    manifest = _manifest(module, XEON)
    head = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"], capture_output=True, text=True).stdout
    assert manifest["runs"] == ["rlpd-s0-abc"] and manifest["code_commit"] == head.strip()
    assert manifest["environment"] == XEON
    assert (module.RECORDS / module.set_name(XEON) / "requirements.txt").read_text() == "torch==2.11.0\n"

    module.restore(tmp_path / "fresh")
    assert json.loads((tmp_path / "fresh" / "runs" / "rlpd-s0-abc" / "result.json").read_text()) == doc
    assert not (tmp_path / "fresh" / "runs" / "unfinished-run").exists()


def test_a_finished_studys_report_is_kept_without_the_runs_episodes(records, tmp_path):
    module, _ = records
    out = tmp_path / "out"
    _out_with_run(out, "rlpd-s0-abc", {"run_id": "rlpd-s0-abc"})
    (out / "methods").mkdir()
    (out / "methods" / "report.md").write_text("# report\n")
    run = {"run_id": "rlpd-s0-abc", "spec": {"method": "rlpd"}, "scenes": {"dense": {"episodes": [1, 2, 3]}}}
    (out / "methods" / "results.json").write_text(json.dumps({"seeds": 5, "statistics": {}, "runs": [run]}))
    (out / "inputs").mkdir()  # an unfinished study (no report yet) is not kept
    module.save(out)
    study = module.RECORDS / module.set_name(XEON) / "studies"
    assert (study / "methods" / "report.md").read_text() == "# report\n"
    kept = json.loads(gzip.decompress((study / "methods" / "results.json.gz").read_bytes()))
    assert kept == {"seeds": 5, "statistics": {}, "runs": [{"run_id": "rlpd-s0-abc", "spec": {"method": "rlpd"}}]}
    assert not (study / "inputs").exists()
    with pytest.raises(SystemExit) as finished:  # the reruns skip a study some set has finished
        module.study_done("methods")
    with pytest.raises(SystemExit) as unfinished:
        module.study_done("inputs")
    assert (finished.value.code, unfinished.value.code) == (0, 1)

    # A report over a run this set does not hold (say, restored from another machine's set) is not kept.
    foreign = {"run_id": "sac-s0-def", "spec": {"method": "sac"}}
    (out / "methods" / "results.json").write_text(json.dumps({"seeds": 5, "statistics": {}, "runs": [run, foreign]}))
    (out / "methods" / "report.md").write_text("# other report\n")
    module.save(out)
    assert (study / "methods" / "report.md").read_text() == "# report\n"


def test_each_environment_restores_only_its_own_records(records, tmp_path):
    module, _ = records
    _out_with_run(tmp_path / "xeon", "rlpd-s0-abc", {"machine": "xeon"})
    module.save(tmp_path / "xeon")
    module.environment_now[0] = EPYC  # another session's machine: same run id, other stages under it
    module.restore(tmp_path / "epyc")
    assert not (tmp_path / "epyc" / "runs").exists()
    _out_with_run(tmp_path / "epyc", "rlpd-s0-abc", {"machine": "epyc"})
    module.save(tmp_path / "epyc")
    assert module.set_name(EPYC) != module.set_name(XEON)
    assert _manifest(module, EPYC)["runs"] == _manifest(module, XEON)["runs"] == ["rlpd-s0-abc"]

    for environment, machine in ((XEON, "xeon"), (EPYC, "epyc")):
        module.environment_now[0] = environment
        module.restore(tmp_path / f"fresh-{machine}")
        restored = tmp_path / f"fresh-{machine}" / "runs" / "rlpd-s0-abc" / "result.json"
        assert json.loads(restored.read_text()) == {"machine": machine}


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
    assert _manifest(module, XEON)["runs"] == ["run-a"]
    module.environment_now[0] = EPYC  # a new set starts at the records' commit too, not at the changed code
    with pytest.raises(SystemExit, match="code changed"):
        module.save(tmp_path / "out2")


def test_a_save_beside_differently_rebuilt_stages_is_refused(records, tmp_path):
    module, _ = records
    out = tmp_path / "out"
    _out_with_run(out, "run-a", {"a": 1})
    emb = out / "stages" / "embeddings-0123"
    emb.mkdir(parents=True)
    np.savez(emb / "embeddings.npz", depth=np.arange(6, dtype=np.float32))
    module.save(out)
    assert "embeddings-0123" in _manifest(module, XEON)["stages"]

    np.savez(emb / "embeddings.npz", depth=np.arange(6, dtype=np.float32) + 1e-6)  # the same stage, other numbers
    _out_with_run(out, "run-b", {"b": 1})
    with pytest.raises(SystemExit, match="embeddings-0123"):
        module.save(out)
    assert _manifest(module, XEON)["runs"] == ["run-a"]


def _stage2(out: Path, encoder: np.ndarray, planner: np.ndarray, metadata: dict | None = None) -> Path:
    from safetensors.numpy import save_file

    folder = out / "stages" / "depth_planner-0123"
    (folder / "planner").mkdir(parents=True, exist_ok=True)
    save_file({"conv.0.weight": encoder}, str(folder / "depth_encoder.safetensors"), metadata=metadata)
    save_file({"actor_opt.0.step": planner}, str(folder / "planner" / "model.safetensors"))
    return folder


def _reverse_metadata(path: Path) -> None:
    """Rewrite a safetensors file with its header's metadata keys in reverse order (same tensors)."""
    raw = path.read_bytes()
    size = int.from_bytes(raw[:8], "little")
    header = json.loads(raw[8 : 8 + size])
    header["__metadata__"] = dict(reversed(header["__metadata__"].items()))
    text = json.dumps(header, separators=(",", ":")).encode()
    path.write_bytes(len(text).to_bytes(8, "little") + text + raw[8 + size :])


def test_stage_2_is_checked_by_its_tensors_not_its_file_bytes(records, tmp_path):
    module, _ = records
    out = tmp_path / "out"
    _out_with_run(out, "run-a", {"a": 1})
    encoder, planner = np.arange(6, dtype=np.float32), np.zeros(1, np.float32)
    folder = _stage2(out, encoder, planner, {"kind": "k", "spec": "s"})
    module.save(out)
    keys = ["depth_planner-0123/depth_encoder.safetensors", "depth_planner-0123/planner/model.safetensors"]
    assert list(_manifest(module, XEON)["stages"]) == keys

    # the same tensors, the metadata in the other order (which safetensors' writer varies between processes)
    path = folder / "depth_encoder.safetensors"
    before = path.read_bytes()
    _reverse_metadata(path)
    assert path.read_bytes() != before
    _out_with_run(out, "run-b", {"b": 1})
    module.save(out)
    assert _manifest(module, XEON)["runs"] == ["run-a", "run-b"]

    for i, (changed, enc, plan) in enumerate([(keys[0], encoder + 1e-6, planner), (keys[1], encoder, planner + 1)]):
        _stage2(out, enc, plan)  # other weights: the runs (or the logs) would come from another Stage 2
        _out_with_run(out, f"run-c{i}", {"c": i})
        with pytest.raises(SystemExit, match=changed):
            module.save(out)
        assert _manifest(module, XEON)["runs"] == ["run-a", "run-b"]
        _stage2(out, encoder, planner)


def test_stages_still_being_built_and_whole_folder_stage_2_hashes_are_not_compared(records, tmp_path):
    module, _ = records
    out = tmp_path / "out"
    _out_with_run(out, "run-a", {"a": 1})
    building = out / "stages" / "embeddings-0123.partial"
    building.mkdir(parents=True)
    np.savez(building / "embeddings.npz", depth=np.zeros(3, np.float32))
    folder = _stage2(out, np.zeros(2, np.float32), np.zeros(1, np.float32))
    (folder.parent / "depth_planner-0123.resume").mkdir()
    module.save(out)
    manifest = _manifest(module, XEON)
    assert list(manifest["stages"]) == [
        "depth_planner-0123/depth_encoder.safetensors", "depth_planner-0123/planner/model.safetensors"
    ]

    # a manifest from before the per-file tensor hashes: its whole-folder Stage-2 entry stays, and is not compared
    manifest["stages"]["depth_planner-0123"] = "0" * 64
    path = module.RECORDS / module.set_name(XEON) / "manifest.json"
    path.write_text(json.dumps(manifest))
    _out_with_run(out, "run-b", {"b": 1})
    module.save(out)
    manifest = _manifest(module, XEON)
    assert manifest["runs"] == ["run-a", "run-b"] and manifest["stages"]["depth_planner-0123"] == "0" * 64


def test_restore_refuses_other_code_and_pin_brings_back_the_records_code_and_versions(records, tmp_path):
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
    # A later session on the same CPU whose setup resolved a newer MuJoCo: pin installs the set's.
    module.environment_now[0] = {**XEON, "versions": {**XEON["versions"], "mujoco": "4.2.0"}}
    module.pin()
    assert (root / "travdata" / "code.py").read_text() == "X = 1\n"
    assert not (root / "travdata" / "new.py").exists()
    assert module.installed == ["mujoco==4.0.1"]
    module.environment_now[0] = XEON
    module.restore(tmp_path / "fresh")
    assert json.loads((tmp_path / "fresh" / "runs" / "run-a" / "result.json").read_text()) == {"a": 1}
