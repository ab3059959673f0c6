"""MC-dropout inference: the three modes agree with each other and with the n -> infinity limit."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from travdata.errors import EstimatorError
from travdata.label.mc_dropout import mc_dropout, plain_forward
from travdata.label.network import mlp_init


def _inputs(n: int, d: int, seed: int = 1) -> np.ndarray:
    return np.random.default_rng(seed).normal(size=(n, d)).astype(np.float32)


@pytest.mark.parametrize("mode", ["trunk_once", "trunk_shared"])
@pytest.mark.parametrize("p", [0.1, 0.3, 0.6])
def test_sampled_mean_and_std_converge_to_closed_form(p, mode):
    net = mlp_init((10, 32, 16, 1), dropout_p=p, seed=3)
    x = _inputs(6, 10)
    n = 20000
    exact = mc_dropout(net, x, "closed_form")
    sampled = mc_dropout(net, x, mode, passes=n, seed=5)
    # standard errors: of the mean sigma/sqrt(n); of the std about sigma*sqrt((kurtosis-1)/(4n)),
    # bounded here by 1.5 sigma/sqrt(n) for these Bernoulli sums; 5 standard errors keep it from flaking
    se = exact.std / np.sqrt(n)
    np.testing.assert_array_less(np.abs(sampled.mean - exact.mean), 5 * se + 1e-6)
    np.testing.assert_array_less(np.abs(sampled.std - exact.std), 5 * 1.5 * se + 1e-6)


@pytest.mark.parametrize("p", [0.1, 0.5])
def test_trunk_once_equals_naive_with_the_same_seed(p):
    net = mlp_init((10, 24, 12, 1), dropout_p=p, seed=2)
    x = _inputs(40, 10)
    naive = mc_dropout(net, x, "naive", passes=20, seed=11, batch_size=16)
    once = mc_dropout(net, x, "trunk_once", passes=20, seed=11, batch_size=16)
    np.testing.assert_allclose(once.mean, naive.mean, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(once.std, naive.std, rtol=1e-4, atol=1e-5)


@pytest.mark.parametrize("mode", ["trunk_once", "trunk_shared"])
def test_trunk_modes_and_naive_agree_in_distribution_with_different_seeds(mode):
    net = mlp_init((10, 24, 12, 1), dropout_p=0.3, seed=2)
    x = _inputs(3, 10)
    n = 8000
    naive = mc_dropout(net, x, "naive", passes=n, seed=1)
    once = mc_dropout(net, x, mode, passes=n, seed=2)
    se = np.sqrt(2.0) * once.std / np.sqrt(n)
    np.testing.assert_array_less(np.abs(once.mean - naive.mean), 5 * se)
    np.testing.assert_array_less(np.abs(once.std - naive.std), 5 * 1.5 * se)
    assert not np.allclose(once.mean, naive.mean, rtol=0, atol=1e-9), "different seeds must draw different masks"


def test_closed_form_mean_is_the_plain_forward_pass():
    net = mlp_init((10, 24, 1), dropout_p=0.25, seed=4)
    x = _inputs(50, 10)
    np.testing.assert_allclose(mc_dropout(net, x, "closed_form").mean, plain_forward(net, x), rtol=1e-5, atol=1e-6)


def test_closed_form_variance_formula_against_enumerated_masks():
    # a 3-unit last hidden layer has 8 masks: enumerate them and compare the exact moments
    net = mlp_init((4, 3, 1), dropout_p=0.4, seed=7)
    x = _inputs(2, 4)
    with torch.no_grad():
        h = net.features(torch.from_numpy(x)).double().numpy()
    w = net.head.weight.detach().double().numpy()[0]
    b = float(net.head.bias.detach()[0])
    p = 0.4
    means, variances = np.zeros(2), np.zeros(2)
    for bits in range(8):
        m = np.array([(bits >> i) & 1 for i in range(3)], float)
        prob = np.prod(np.where(m == 1, 1 - p, p))
        y = (h * m / (1 - p)) @ w + b
        means += prob * y
        variances += prob * y**2
    variances -= means**2
    got = mc_dropout(net, x, "closed_form")
    np.testing.assert_allclose(got.mean, means, rtol=1e-5)
    np.testing.assert_allclose(got.std, np.sqrt(variances), rtol=1e-5)


def test_wrong_input_width_names_expected_and_found_shapes():
    net = mlp_init((47, 8, 1), dropout_p=0.1)
    with pytest.raises(EstimatorError, match=r"\(N, 47\).*\(5, 45\)"):
        mc_dropout(net, np.zeros((5, 45), np.float32))


@pytest.mark.parametrize("passes", [1, 0, -3, 10**12])
@pytest.mark.parametrize("mode", ["naive", "trunk_once", "trunk_shared"])
def test_passes_outside_the_range_are_refused_saying_the_range(passes, mode):
    net = mlp_init((4, 8, 1), dropout_p=0.1)
    with pytest.raises(EstimatorError, match=r"must be an integer from 2 to 100000, got"):
        mc_dropout(net, np.zeros((5, 4), np.float32), mode, passes=passes)


def test_chunks_shrink_with_many_passes_and_naive_still_matches_trunk_once(monkeypatch):
    """With the chunk bound lowered, 200 passes split 30 frames into chunks of 2; both modes chunk alike."""
    import travdata.label.mc_dropout as mc

    net = mlp_init((6, 16, 8, 1), dropout_p=0.3, seed=4)
    x = _inputs(30, 6)
    whole = mc_dropout(net, x, "trunk_once", passes=200, seed=9)
    monkeypatch.setattr(mc, "MAX_CHUNK_VALUES", 200 * 8 * 2)
    naive = mc_dropout(net, x, "naive", passes=200, seed=9)
    once = mc_dropout(net, x, "trunk_once", passes=200, seed=9)
    np.testing.assert_allclose(naive.mean, once.mean, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(naive.std, once.std, rtol=1e-5, atol=1e-6)
    assert not np.allclose(once.std, whole.std, rtol=1e-9, atol=0)  # other chunks, other masks: really chunked
    np.testing.assert_allclose(once.std, whole.std, rtol=0.25)  # the same distribution
