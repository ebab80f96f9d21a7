"""Intervals over replicates (Student t) and of success fractions (Wilson)."""

import math

import numpy as np
import pytest
from scipy import stats

from bbstudy.analysis.uncertainty import replicate_interval, wilson_interval


def test_replicate_interval_matches_a_hand_computation():
    values = [1.2, 1.5, 1.1, 1.4, 1.3]
    mean = sum(values) / 5
    s = math.sqrt(sum((v - mean) ** 2 for v in values) / 4)
    half = stats.t.ppf(0.975, 4) * s / math.sqrt(5)
    got = replicate_interval(values, 0.95)
    assert got == pytest.approx((1.3, 1.3 - half, 1.3 + half), rel=1e-12)
    # a lower confidence gives a narrower interval
    _, low90, high90 = replicate_interval(values, 0.90)
    assert high90 - low90 < 2 * half


def test_replicate_interval_ignores_non_finite_values_and_needs_two():
    assert replicate_interval([1.0, np.nan, 3.0]) == pytest.approx(
        (2.0, 2.0 - stats.t.ppf(0.975, 1) * math.sqrt(2) / math.sqrt(2), 2.0 + stats.t.ppf(0.975, 1))
    )
    mean, low, high = replicate_interval([0.7, np.nan])
    assert mean == 0.7 and math.isnan(low) and math.isnan(high)
    assert all(math.isnan(v) for v in replicate_interval([]))
    assert replicate_interval([2.0, 2.0, 2.0]) == (2.0, 2.0, 2.0)
    with pytest.raises(ValueError, match="confidence"):
        replicate_interval([1.0, 2.0], confidence=1.0)


def test_wilson_interval_matches_the_formula_and_stays_in_the_unit_interval():
    z = stats.norm.ppf(0.975)
    k, n = 7, 20
    p = k / n
    centre = (p + z**2 / (2 * n)) / (1 + z**2 / n)
    half = z * math.sqrt(p * (1 - p) / n + z**2 / (4 * n**2)) / (1 + z**2 / n)
    low, high = wilson_interval([k, 0, 20, 0], [n, 20, 20, 0])
    assert (low[0], high[0]) == pytest.approx((centre - half, centre + half), rel=1e-12)
    assert low[1] == 0.0 and 0.0 < high[1] < 0.2
    assert 0.8 < low[2] < 1.0 and high[2] == 1.0  # exact, not 1 - 1e-17
    for n in range(1, 40):  # the point estimate is always inside, to the last bit
        k = np.arange(n + 1)
        lo, hi = wilson_interval(k, np.full(n + 1, n))
        assert (lo <= k / n).all() and (k / n <= hi).all() and lo[0] == 0.0 and hi[-1] == 1.0
    assert math.isnan(low[3]) and math.isnan(high[3])
