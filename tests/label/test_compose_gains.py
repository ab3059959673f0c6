"""The trust gains of w1 = clip(a - b sigma, 0, 1) are checked when built: finite and positive, as the paper needs."""

from __future__ import annotations

import math

import pytest

from travdata.errors import EstimatorError
from travdata.label.compose import Gains


@pytest.mark.parametrize(("a", "b"), [(math.nan, 1.0), (1.0, math.inf), (-math.inf, 1.0), (0.0, 1.0), (1.0, -2.0)])
def test_gains_refuse_non_finite_or_non_positive_values(a: float, b: float) -> None:
    with pytest.raises(EstimatorError, match="finite and positive"):
        Gains(a, b)


def test_gains_keep_finite_positive_values() -> None:
    gains = Gains(1.5, 0.25)
    assert (gains.a, gains.b) == (1.5, 0.25)
