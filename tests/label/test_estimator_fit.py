"""`fit_estimator` (Algorithm 1 on the simulator) end to end on a tiny budget: it writes a usable file."""

from __future__ import annotations

import numpy as np
import pytest

from travdata.eval.estimator_fit import EstimatorFitConfig, fit_estimator
from travdata.label.estimator_file import load_estimator

TINY = {"episodes": 3, "episode_s": 2.0, "epochs": 2}


def test_value_fit_writes_an_estimator_with_its_report(tmp_path):
    out = tmp_path / "est.safetensors"
    result = fit_estimator(EstimatorFitConfig(**TINY), out)
    est = load_estimator(out)
    assert est.sha256 == result.sha256 and est.estimator.method == "value"
    assert est.estimator.v_terrain.dropout_p == 0.1
    report = est.estimator.provenance
    for key in ("v_flat", "v_terrain", "sigma", "test", "gains", "command"):
        assert key in report
    assert report["gains"]["b"] == pytest.approx(est.estimator.gains.b)
    assert np.isfinite(report["sigma"]["unseen_friction"]["ratio_to_seen_mean"])


@pytest.mark.parametrize("method", ["sysid", "tracking"])
def test_baseline_fits_write_their_method(tmp_path, method):
    out = tmp_path / f"{method}.safetensors"
    fit_estimator(EstimatorFitConfig(method=method, **TINY), out)
    assert load_estimator(out).estimator.method == method
