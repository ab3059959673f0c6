"""`travdata.io.provenance`: one record of version, commit, packages and machine, the same in every output."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from importlib.metadata import version
from pathlib import Path

import jsonschema
import pytest
from travdata.schemas import load_schema, validate

import travdata
from travdata.errors import ConfigError
from travdata.eval.benchmark.runner import provenance_fields
from travdata.io import provenance as provenance_module
from travdata.io.convert.convert_log import ConvertOptions
from travdata.io.convert.convert_many import convert_logs, read_provenance
from travdata.io.convert.mapping import load_mapping
from travdata.io.logs.open_log import group_logs
from travdata.io.provenance import PACKAGES, PROVENANCE_KEY, current_provenance, git_commit, package_version
from travdata.label.estimator_file import load_estimator
from travdata.label.relabel import RECORD_FILE, relabel_dataset
from travdata.sim.record import read_scene_info, record, sidecar_path

CHECKOUT = Path(travdata.__file__).resolve().parent.parent
HEAVY = ("torch", "mujoco", "lerobot", "gymnasium", "rosbags", "mcap")


@pytest.fixture(scope="module")
def outputs(tmp_path_factory: pytest.TempPathFactory) -> dict[str, dict]:
    """The records of one chain: 0.5 s recorded in simulation, converted at 5 Hz, relabelled (builtin estimator)."""
    base = tmp_path_factory.mktemp("chain")
    log = base / "run.mcap"
    record(log, scene="sparse", demonstrator="human", seconds=0.5, fmt="mcap", seed=1)
    convert_logs(group_logs([log]), base / "ds", load_mapping(), ConvertOptions(fps=5.0), executor="inline")
    relabel_dataset(base / "ds", base / "relabelled", load_estimator("builtin"))
    return {
        "sim record (mcap metadata)": read_scene_info(log),
        "sim record (sidecar)": json.loads(sidecar_path(log).read_text()),
        "convert": read_provenance(base / "ds"),
        "relabel": json.loads((base / "relabelled" / RECORD_FILE).read_text()),
        "benchmark": provenance_fields(),
    }


@pytest.mark.parametrize(
    "output", ["sim record (mcap metadata)", "sim record (sidecar)", "convert", "relabel", "benchmark"]
)
def test_every_output_carries_this_processs_provenance(outputs: dict[str, dict], output: str) -> None:
    doc = outputs[output]
    assert doc[PROVENANCE_KEY] == current_provenance().to_dict()
    assert doc["travdata_version"] == travdata.__version__


def test_the_conversion_record_validates_with_its_provenance(outputs: dict[str, dict]) -> None:
    validate(outputs["convert"], "conversion_meta", "meta/travdata.json")
    broken = {**outputs["convert"], PROVENANCE_KEY: {**outputs["convert"][PROVENANCE_KEY], "git_commit": 1}}
    with pytest.raises(ConfigError, match="provenance/git_commit"):
        validate(broken, "conversion_meta", "meta/travdata.json")


def test_results_json_keeps_its_older_fields_in_step_with_the_provenance(outputs: dict[str, dict]) -> None:
    fields = outputs["benchmark"]
    prov = fields[PROVENANCE_KEY]
    assert fields["git_commit"] == prov["git_commit"]
    assert fields["versions"]["python"] == prov["python"]
    assert fields["versions"]["travdata"] == prov["travdata_version"]
    assert {k: fields["versions"][k] for k in PACKAGES} == {k: v or "unknown" for k, v in prov["packages"].items()}
    assert {k: fields["machine"][k] for k in prov["machine"]} == prov["machine"]
    schema = load_schema("benchmark_results")
    assert schema["properties"][PROVENANCE_KEY] == {"$ref": "#/$defs/provenance"}
    jsonschema.Draft202012Validator({"$defs": schema["$defs"], "$ref": "#/$defs/provenance"}).validate(prov)


def test_both_schemas_define_provenance_alike() -> None:
    benchmark, conversion = load_schema("benchmark_results"), load_schema("conversion_meta")
    assert benchmark["$defs"]["provenance"] == conversion["$defs"]["provenance"]


def test_commit_is_this_checkouts_head() -> None:
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=CHECKOUT, capture_output=True, text=True, check=True)
    commit, dirty = git_commit()
    assert commit == head.stdout.strip()
    assert isinstance(dirty, bool)


def _git(repo: Path, *args: str) -> None:
    subprocess.run(["git", "-c", "user.name=t", "-c", "user.email=t@t", "-C", str(repo), *args], check=True,
                   capture_output=True)


@pytest.fixture
def checkout(tmp_path: Path) -> Path:
    """A git repository with one commit whose top level holds a `travdata/` package folder."""
    (tmp_path / "travdata").mkdir()
    (tmp_path / "travdata" / "__init__.py").write_text("")
    _git(tmp_path, "init", "-q")
    _git(tmp_path, "add", "travdata/__init__.py")
    _git(tmp_path, "commit", "-q", "-m", "one")
    return tmp_path


@pytest.mark.parametrize("modified", [False, True])
def test_a_modified_tracked_file_marks_the_tree_dirty(checkout: Path, monkeypatch, modified: bool) -> None:
    monkeypatch.setattr(provenance_module, "PACKAGE_DIR", checkout / "travdata")
    if modified:
        (checkout / "travdata" / "__init__.py").write_text("x = 1\n")
    (checkout / "untracked.txt").write_text("not part of the tree\n")
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=checkout, capture_output=True, text=True, check=True)
    assert git_commit() == (head.stdout.strip(), modified)


@pytest.mark.parametrize("where", ["no repository", "a package folder below the top level", "no git program"])
def test_outside_a_checkout_there_is_no_commit(checkout: Path, tmp_path_factory, monkeypatch, where: str) -> None:
    package = {
        "no repository": tmp_path_factory.mktemp("wheel") / "travdata",
        # a wheel installed into a virtual environment that itself lies inside some repository
        "a package folder below the top level": checkout / ".venv" / "site-packages" / "travdata",
        "no git program": checkout / "travdata",
    }[where]
    package.mkdir(parents=True, exist_ok=True)
    monkeypatch.setattr(provenance_module, "PACKAGE_DIR", package)
    if where == "no git program":
        monkeypatch.setenv("PATH", str(tmp_path_factory.mktemp("empty_path")))
    assert git_commit() == (None, None)


def test_versions_are_the_installed_distributions() -> None:
    prov = current_provenance().to_dict()
    assert prov["packages"] == {name: version(name) for name in PACKAGES}
    assert package_version("travdata-no-such-distribution") is None
    assert prov["machine"]["cpus"] == os.cpu_count()


def test_the_module_imports_no_heavy_package() -> None:
    code = (
        "import json, sys\n"
        "from travdata.io.provenance import current_provenance\n"
        "current_provenance()\n"
        f"print(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, cwd=CHECKOUT)
    assert json.loads(proc.stdout) == []
