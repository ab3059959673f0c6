"""Estimator files: round trip, schema-validated header, and clear refusals of files that do not fit."""

from __future__ import annotations

import json

import numpy as np
import pytest
from label_builders import STAND, synthetic_frames, value_estimator
from safetensors.numpy import load_file, save_file

from travdata.errors import EstimatorError, FeatureSpecError
from travdata.io.critic_obs import default_critic_spec
from travdata.label.estimator_file import HEADER_KEY, EstimatorFile, load_estimator
from travdata.label.estimators import check_features, make_estimator


def _columns(n=30):
    return synthetic_frames(n, np.random.default_rng(0), np.arange(n) >= n // 2)


def test_round_trip_gives_the_same_estimates(tmp_path):
    original = value_estimator()
    path = tmp_path / "est.safetensors"
    sha = original.save(path)
    loaded = load_estimator(path)
    assert loaded.sha256 == sha and len(sha) == 64
    assert loaded.estimator.header() == original.header()
    cols = _columns()
    ep = np.zeros(30, int)
    a = make_estimator(original).estimate(cols, ep, 10.0)
    b = make_estimator(loaded.estimator).estimate(cols, ep, 10.0)
    np.testing.assert_allclose(a.cost, b.cost, rtol=1e-6)
    np.testing.assert_allclose(a.sigma, b.sigma, rtol=1e-6)


def _rewrite_header(path, edit):
    from safetensors import safe_open

    with safe_open(str(path), "numpy") as f:
        head = json.loads(f.metadata()[HEADER_KEY])
    tensors = load_file(str(path))
    edit(head, tensors)
    save_file(tensors, str(path), metadata={HEADER_KEY: json.dumps(head)})


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda h, t: h.update(gains={"a": 1.0, "b": -1.0}), r"gains/b"),
        (lambda h, t: h["v_terrain"]["dropout"].update(position="after_input"), r"before_output"),
        (lambda h, t: h.pop("v_flat"), r"'v_flat' is a required property"),
        (lambda h, t: h.update(format_version=99), r"version 99 is not supported"),
        (
            lambda h, t: t.update({"v_terrain.layers.0.weight": np.zeros((32, 40), np.float32)}),
            r"shape \(32, 40\).*expects \(32, 47\)",
        ),
        (lambda h, t: h.update(gains={"a": float("inf"), "b": 2.0}), r"gains a and b must be finite"),
        (lambda h, t: h.update(passes=10**12), r"passes: 1000000000000 is greater than the maximum of 100000"),
        (lambda h, t: t["v_terrain.layers.1.weight"].__setitem__((0, 0), np.nan), r"v_terrain.layers.1.weight holds"),
        (lambda h, t: t["v_flat.layers.0.bias"].__setitem__(0, -np.inf), r"tensor v_flat.layers.0.bias holds 1 "),
    ],
    ids=["negative-gain", "dropout-position", "missing-v-flat", "version", "weight-shape", "infinite-gain",
         "passes-1e12", "nan-weight", "inf-bias"],
)
def test_bad_file_is_refused_with_the_reason(estimator_path, edit, message):
    _rewrite_header(estimator_path, edit)
    with pytest.raises(EstimatorError, match=message) as info:
        load_estimator(estimator_path)
    assert str(estimator_path) in str(info.value)


def test_a_nan_normaliser_is_refused_naming_the_tensor(tmp_path):
    import torch

    from travdata.label.network import Normalizer, ValueNet

    spec = default_critic_spec(STAND)
    good = value_estimator()
    std = torch.ones(spec.size)
    std[3] = float("nan")
    net = ValueNet(good.v_terrain.linear_layers(), "elu", 0.2, Normalizer(torch.zeros(spec.size), std, 0.01))
    with pytest.raises(EstimatorError, match=r"tensor v_terrain.normalizer.std holds 1 non-finite"):
        EstimatorFile(method="value", critic_input=spec, v_terrain=net, v_flat=good.v_flat)


@pytest.mark.parametrize("passes", [0, 1, 100_001, 10**12])
def test_passes_out_of_range_are_refused_when_built(passes):
    with pytest.raises(EstimatorError, match=r"from 2 to 100000"):
        value_estimator(passes=passes)


def test_save_creates_missing_parent_folders_and_leaves_no_temporary_file(tmp_path):
    path = tmp_path / "new" / "deeper" / "est.safetensors"
    value_estimator().save(path)
    assert load_estimator(path).estimator.method == "value"
    assert sorted(p.name for p in path.parent.iterdir()) == ["est.safetensors"]


def test_a_bare_critic_is_not_an_estimator(tmp_path):
    path = tmp_path / "critic.safetensors"
    save_file({"critic.0.weight": np.zeros((4, 47), np.float32)}, str(path))
    with pytest.raises(EstimatorError, match="estimator import"):
        load_estimator(path)


def test_spec_that_does_not_match_the_critic_is_refused():
    spec = default_critic_spec(STAND[:6])  # a 6-joint spec builds 29 values, the critic reads 47
    with pytest.raises(EstimatorError, match="V_terrain expects 47 inputs but the critic input spec builds 29"):
        EstimatorFile(
            method="value",
            critic_input=spec,
            v_terrain=value_estimator().v_terrain,
            v_flat=value_estimator().v_flat,
        )


def test_missing_and_misshapen_features_are_all_reported_with_shapes():
    est = make_estimator(value_estimator())
    shapes = {k: (v.shape[1],) for k, v in _columns().items()}
    shapes.pop("observation.joints.velocity")
    shapes.pop("observation.imu.orientation")
    shapes["locomotion.joint_targets"] = (8,)
    with pytest.raises(FeatureSpecError) as info:
        check_features(est.requirements(), shapes, "dataset X")
    text = str(info.value)
    assert "missing feature 'observation.joints.velocity' (expected 12 values per frame)" in text
    assert "missing feature 'observation.imu.orientation' (expected 4 values per frame)" in text
    assert "'locomotion.joint_targets': expected 12 values per frame, found shape (8,)" in text


@pytest.mark.parametrize(
    ("name", "method"), [("builtin", "value"), ("builtin:sysid", "sysid"), ("builtin:tracking", "tracking")]
)
def test_builtin_estimators_load_with_their_method(name, method):
    loaded = load_estimator(name)
    assert loaded.estimator.method == method and loaded.path.parent.name == "assets"


def test_unknown_builtin_names_the_choices():
    with pytest.raises(EstimatorError, match="builtin:sysid"):
        load_estimator("builtin:magic")
