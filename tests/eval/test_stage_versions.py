"""A benchmark stage's cache key changes when its output does: every stage rebuilt on a small profile must give
its recorded fingerprint (tests/eval/data/stage_fingerprints.json) unless its key has changed.

Re-record with `python -m travdata.eval.benchmark.fingerprint --record` after bumping a stage's version.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

import pytest

from travdata.eval.benchmark import fingerprint as fp

RECORD = Path(__file__).parent / "data" / "stage_fingerprints.json"
"""The record beside this test (fp.RECORD_FILE in a source checkout, where `--record` writes)."""


@pytest.fixture(scope="module")
def recorded() -> dict[str, Any]:
    doc = fp.load_record(RECORD)
    assert doc, f"{RECORD} is missing: run `{fp.RECORD_COMMAND}`"
    return doc


@pytest.fixture(scope="module")
def keys() -> dict[str, tuple[dict[str, Any], str]]:
    """Every stage's key as the benchmark builds it, and where (nothing is built)."""
    return fp.stage_keys()


@pytest.fixture(scope="module")
def current(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """Every stage built on the guard's profile, once for the module (about 30 CPU-seconds)."""
    return fp.current_document(tmp_path_factory.mktemp("stages"))


def test_the_record_covers_every_stage(recorded: dict[str, Any]) -> None:
    missing = sorted(set(fp.STAGES) - set(recorded["stages"]))
    assert not missing, f"stages {missing} have no recorded fingerprint: run `{fp.RECORD_COMMAND}`"


@pytest.mark.parametrize("stage", fp.STAGES)
def test_the_stage_key_is_the_recorded_one(stage: str, recorded: dict[str, Any], keys: dict) -> None:
    """Cheap (no stage is built): a bumped version or a changed config says to re-record."""
    key, where = keys[stage]
    problem = fp.key_problem(stage, recorded, key, where)
    if problem is not None:
        pytest.fail(problem, pytrace=False)


@pytest.mark.slow
@pytest.mark.parametrize("stage", fp.STAGES)
def test_an_unchanged_stage_key_means_an_unchanged_output(
    stage: str, recorded: dict[str, Any], current: dict[str, Any]
) -> None:
    problem = fp.check_stage(stage, recorded, current)
    if problem is not None:
        pytest.fail(problem, pytrace=False)


# The guard's verdicts, on the recorded document with one number or version changed (nothing is built).


def _with(recorded: dict[str, Any], stage: str, path: list[Any], value: Any) -> dict[str, Any]:
    """A copy of `recorded` whose stage `stage` has `value` at `path` (keys and indices) of its entry."""
    doc = copy.deepcopy(recorded)
    node = doc["stages"][stage]
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value
    return doc


def _first_number(value: Any, path: list[Any] | None = None) -> tuple[list[Any], float]:
    """Path to and value of the first float inside a fingerprint (dict keys in sorted order)."""
    path = [] if path is None else path
    if isinstance(value, dict):
        for k in sorted(value):
            found = _first_number(value[k], [*path, k])
            if found[0]:
                return found
    if isinstance(value, list):
        for i, v in enumerate(value):
            found = _first_number(v, [*path, i])
            if found[0]:
                return found
    if isinstance(value, float):
        return path, value
    return [], 0.0


def _beyond_tolerance(value: float) -> float:
    return value * (1 + 100 * fp.REL_TOL) + 100 * fp.ABS_TOL


def test_the_recorded_document_passes_its_own_check(recorded: dict[str, Any]) -> None:
    assert [fp.check_stage(s, recorded, recorded) for s in fp.STAGES] == [None] * len(fp.STAGES)


@pytest.mark.parametrize("stage", fp.STAGES)
def test_a_changed_output_under_the_same_key_names_the_stage_and_where_to_bump(
    stage: str, recorded: dict[str, Any]
) -> None:
    path, value = _first_number(recorded["stages"][stage]["fingerprint"])
    assert path, f"the fingerprint of {stage} holds no float"
    changed = _with(recorded, stage, ["fingerprint", *path], _beyond_tolerance(value))
    problem = fp.check_stage(stage, recorded, changed)
    assert problem is not None
    where = recorded["stages"][stage]["where"]
    assert problem.startswith(
        f"stage {stage}'s output changed but its version did not: bump the version in {where} "
        f"and run `{fp.RECORD_COMMAND}` to re-record."
    )
    assert "/".join(map(str, path)) in problem  # the differing number is named
    assert Path(where.split(":")[0]).suffix == ".py"


def test_a_change_upstream_is_named_in_the_downstream_stage_message(recorded: dict[str, Any]) -> None:
    changed = recorded
    for stage in ("depth_planner", "logs"):
        path, value = _first_number(recorded["stages"][stage]["fingerprint"])
        changed = _with(changed, stage, ["fingerprint", *path], _beyond_tolerance(value))
    problem = fp.check_stage("logs", recorded, changed)
    assert problem is not None and "Stages it depends on changed too (depth_planner)" in problem
    assert "depends on" not in (fp.check_stage("depth_planner", recorded, changed) or "")


def test_a_difference_within_the_tolerance_passes(recorded: dict[str, Any]) -> None:
    path, value = _first_number(recorded["stages"]["relabel"]["fingerprint"])
    nudged = _with(recorded, "relabel", ["fingerprint", *path], value * (1 + fp.REL_TOL / 10))
    assert fp.check_stage("relabel", recorded, nudged) is None


def test_a_bumped_version_asks_to_re_record(recorded: dict[str, Any]) -> None:
    entry = recorded["stages"]["dataset"]
    bumped = {**entry["key"], "version": entry["version"] + 1}
    problem = fp.key_problem("dataset", recorded, bumped, entry["where"])
    assert problem is not None
    assert f"version changed from {entry['version']} to {entry['version'] + 1} ({entry['where']})" in problem
    assert problem.endswith(f"re-record with `{fp.RECORD_COMMAND}`")


def test_a_changed_config_under_the_same_version_asks_to_re_record(recorded: dict[str, Any]) -> None:
    entry = recorded["stages"]["rgb_encoder"]
    changed = {**entry["key"], "colour_steps": entry["key"]["colour_steps"] + 1}
    problem = fp.key_problem("rgb_encoder", recorded, changed, entry["where"])
    assert problem is not None and "its key changed" in problem and fp.RECORD_COMMAND in problem


def test_the_recorded_keys_are_their_recorded_digests(recorded: dict[str, Any]) -> None:
    """The guard's unit tests above start from recorded keys; each must be the key its digest names."""
    for stage in fp.STAGES:
        entry = recorded["stages"][stage]
        assert fp.key_problem(stage, recorded, entry["key"], entry["where"]) is None, stage


def test_a_stage_missing_from_the_record_asks_to_record_it(recorded: dict[str, Any]) -> None:
    doc = copy.deepcopy(recorded)
    del doc["stages"]["embeddings"]
    problem = fp.check_stage("embeddings", doc, recorded)
    assert problem == f"stage embeddings has no recorded fingerprint: run `{fp.RECORD_COMMAND}` to record it"
