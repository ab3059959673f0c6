"""`travdata estimator import --input-spec` on bad input: one line, exit 2, nothing written."""

from __future__ import annotations

from pathlib import Path

import pytest
from bad_input_helpers import assert_one_line_error, run_cli, tree_state
from test_cli_critic_spec import rsl_rl_checkpoint


@pytest.fixture
def ckpt(tmp_path: Path) -> Path:
    """A 48-input rsl_rl checkpoint (legged_gym's Go1 observation)."""
    return rsl_rl_checkpoint(tmp_path / "model_1500.pt")


def _spec_file(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "spec.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize(
    ("extra", "fragments"),
    [
        (["--flat-from", "builtin"],
         ("model_1500.pt: the critic reads 48 inputs but the critic input spec of --flat-from builtin builds 47",
          "--input-spec")),
        (["--input-spec", "legged_gym-go1", "--flat-from", "builtin"],
         ("--flat-from builtin", "another input (47 values", "--flat-from nominal")),
        (["--flat-from", "nominal"], ("--flat-from nominal", "needs the critic's input spec")),
        (["--input-spec", "legged_gym-a2", "--flat-from", "nominal"],
         ("no critic input spec preset", "legged_gym-go1")),
    ],
)
def test_a_foreign_critic_is_never_paired_with_the_builtin_v_flat(ckpt, tmp_path, capsys, monkeypatch, extra,
                                                                   fragments) -> None:
    out = tmp_path / "out" / "est.safetensors"
    before = tree_state(tmp_path)
    outcome = run_cli(["estimator", "import", ckpt, "-o", out, *extra], capsys, monkeypatch)
    assert_one_line_error(outcome, *fragments)
    assert tree_state(tmp_path) == before


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("format: travdata.critic_input_spec\nblocks: [{feature: action, size: 3, scael: [1.0]}]\n", "scael"),
        ("format: travdata.critic_input_spec\nblocks: [{feature: action, size: 48, scale: [.nan]}]\n", "finite"),
        ("format: travdata.critic_input_spec\nblocks: [{feature: action, size: 47}]\n", "builds 47"),
        ("format: [\n", "YAML error"),
    ],
)
def test_a_bad_spec_file_is_one_line_naming_it(ckpt, tmp_path, capsys, monkeypatch, text, fragment) -> None:
    spec = _spec_file(tmp_path, text)
    out = tmp_path / "out" / "est.safetensors"
    before = tree_state(tmp_path)
    outcome = run_cli(["estimator", "import", ckpt, "--input-spec", spec, "--flat-from", "nominal", "-o", out],
                      capsys, monkeypatch)
    assert_one_line_error(outcome, str(spec), fragment)
    assert tree_state(tmp_path) == before
