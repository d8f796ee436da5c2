"""Statistics of the leaderboard against known values."""

import math

import numpy as np
import pytest

from swarmzoo.eval import stats


def test_wilson_known_value_8_of_10():
    iv = stats.wilson_interval(8, 10)
    assert iv.estimate == pytest.approx(0.8)
    assert iv.lo == pytest.approx(0.4902, abs=5e-4)
    assert iv.hi == pytest.approx(0.9433, abs=5e-4)
    assert iv.n == 10


def test_wilson_edges_and_errors():
    # At 0/n and n/n the Wilson bounds reduce to z^2 / (n + z^2) and n / (n + z^2).
    z2 = 1.959964 ** 2
    zero = stats.wilson_interval(0, 10)
    assert zero.lo == 0.0 and zero.hi == pytest.approx(z2 / (10 + z2), rel=1e-5)
    full = stats.wilson_interval(10, 10)
    assert full.hi == 1.0 and full.lo == pytest.approx(10 / (10 + z2), rel=1e-5)
    assert stats.wilson_interval(0, 0).n == 0 and math.isnan(stats.wilson_interval(0, 0).estimate)
    # Higher confidence widens the interval.
    assert stats.wilson_interval(8, 10, 0.99).lo < stats.wilson_interval(8, 10, 0.95).lo
    with pytest.raises(ValueError, match="successes"):
        stats.wilson_interval(11, 10)
    with pytest.raises(ValueError, match="confidence"):
        stats.wilson_interval(1, 2, confidence=1.5)
    rate = stats.success_rate([True, False, True, True])
    assert rate.estimate == pytest.approx(0.75) and rate.n == 4


def test_iqm_of_one_to_eight():
    # Middle 50% of 1..8 is 3, 4, 5, 6.
    assert stats.iqm(np.arange(1, 9)) == pytest.approx(4.5)
    # An outlier moves the mean, not the IQM.
    assert stats.iqm([1, 2, 3, 4, 5, 6, 7, 1000]) == pytest.approx(4.5)
    assert math.isnan(stats.iqm([math.nan]))


def test_bootstrap_contains_estimate_and_shrinks_with_n():
    rng = np.random.default_rng(1)
    small = rng.normal(10.0, 2.0, size=20)
    large = rng.normal(10.0, 2.0, size=2000)
    for fn in (stats.mean_ci, stats.iqm_ci):
        a = fn(small, seed=3)
        b = fn(large, seed=3)
        assert a.lo <= a.estimate <= a.hi
        assert b.lo <= b.estimate <= b.hi
        assert (b.hi - b.lo) < 0.5 * (a.hi - a.lo)
    m = stats.mean_ci(small, seed=3)
    assert m.estimate == pytest.approx(small.mean())


def test_bootstrap_mean_interval_matches_the_normal_theory_width():
    # For n = 2000 normal values the bootstrap distribution of the mean is close to normal with
    # standard error sigma / sqrt(n): the 95% interval is about mean -+ 1.96 * s / sqrt(n).
    x = np.random.default_rng(11).normal(5.0, 3.0, size=2000)
    iv = stats.mean_ci(x, seed=0, n_resamples=4000)
    half = 1.959964 * x.std(ddof=1) / math.sqrt(x.size)
    assert iv.lo == pytest.approx(x.mean() - half, abs=0.15 * half)
    assert iv.hi == pytest.approx(x.mean() + half, abs=0.15 * half)


def test_iqm_interval_of_constant_values_collapses():
    iv = stats.iqm_ci([7.5] * 12, seed=0, n_resamples=100)
    assert (iv.estimate, iv.lo, iv.hi, iv.n) == (7.5, 7.5, 7.5, 12)


def test_bootstrap_determinism_and_nan_dropping():
    x = [3.0, 1.0, 4.0, 1.0, 5.0, 9.0, 2.0, 6.0, math.nan]
    a = stats.mean_ci(x, seed=7)
    b = stats.mean_ci(x, seed=7)
    c = stats.mean_ci(x, seed=8)
    assert a == b
    assert (a.lo, a.hi) != (c.lo, c.hi)
    assert a.n == 8
    g1 = stats.iqm_ci(x, seed=np.random.default_rng(5))
    g2 = stats.iqm_ci(x, seed=np.random.default_rng(5))
    assert g1 == g2
    empty = stats.mean_ci([math.nan, math.nan])
    assert empty.n == 0 and empty.format() == "n/a"


def test_stratified_bootstrap_keeps_strata_mix():
    # Two scenarios with very different levels and no within-scenario spread: a stratified
    # resample always has the same mix, so the interval collapses onto the mean; an
    # unstratified one re-weights the scenarios and is wide.
    x = np.array([0.0] * 10 + [100.0] * 10)
    strata = ["a"] * 10 + ["b"] * 10
    strat = stats.mean_ci(x, strata=strata, seed=0)
    plain = stats.mean_ci(x, seed=0)
    assert strat.lo == pytest.approx(50.0) and strat.hi == pytest.approx(50.0)
    assert plain.hi - plain.lo > 20.0
    with pytest.raises(ValueError, match="strata"):
        stats.mean_ci(x, strata=["a"])


def test_summarize_and_format():
    s = stats.summarize([1.0, 2.0, 3.0, 4.0], seed=0, n_resamples=200)
    assert set(s) == {"mean", "iqm"}
    assert s["mean"]["estimate"] == pytest.approx(2.5)
    assert stats.Interval(1.234, 1.0, 1.5, 3).format("{:.2f}") == "1.23 [1.00, 1.50]"
    with pytest.raises(TypeError, match="seed"):
        stats.mean_ci([1.0], seed=1.5)
