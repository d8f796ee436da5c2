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
    z2 = 1.959964**2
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


def test_paired_constant_shift_gives_a_degenerate_interval_at_the_shift():
    a = np.random.default_rng(2).uniform(20.0, 60.0, size=20)
    d = stats.paired_difference(a, a + 2.5, seed=0)
    assert d.estimate == pytest.approx(2.5)
    assert d.lo == pytest.approx(2.5) and d.hi == pytest.approx(2.5)
    assert d.lo <= d.estimate <= d.hi
    assert (d.n, d.n_seeds, d.significant, d.excludes_zero) == (20, 20, True, True)
    # B - A: B faster gives a negative difference.
    faster = stats.paired_difference(a, a - 4.0, seed=0)
    assert faster.estimate == pytest.approx(-4.0) and faster.hi < 0 and faster.significant
    same = stats.paired_difference(a, a, seed=0)
    assert (same.estimate, same.lo, same.hi, same.significant) == (0.0, 0.0, 0.0, False)


def test_paired_symmetric_noise_around_zero_contains_zero():
    a = np.random.default_rng(3).uniform(20.0, 60.0, size=30)
    e = np.random.default_rng(4).normal(0.0, 3.0, size=15)
    b = a + np.concatenate([e, -e])  # differences exactly symmetric about zero
    d = stats.paired_difference(a, b, seed=0)
    assert d.estimate == pytest.approx(0.0, abs=1e-12)
    assert d.lo < 0.0 < d.hi and not d.significant and not d.excludes_zero
    # Symmetric about zero, so the percentile interval is nearly symmetric too.
    assert d.lo == pytest.approx(-d.hi, rel=0.25)


def test_paired_interval_matches_the_normal_theory_width():
    rng = np.random.default_rng(5)
    a = rng.uniform(20.0, 60.0, size=2000)
    diff = rng.normal(1.0, 2.0, size=2000)
    d = stats.paired_difference(a, a + diff, seed=0, n_resamples=4000)
    half = 1.959964 * diff.std(ddof=1) / math.sqrt(diff.size)
    assert d.estimate == pytest.approx(diff.mean())
    assert d.lo == pytest.approx(diff.mean() - half, abs=0.15 * half)
    assert d.hi == pytest.approx(diff.mean() + half, abs=0.15 * half)


def test_pairing_removes_the_shared_seed_difficulty():
    # Seeds differ a lot in difficulty (20..80 s); B is 1 s faster on every seed, +-0.2 s. The
    # two per-policy intervals overlap, but the paired difference is clearly below zero.
    rng = np.random.default_rng(6)
    a = rng.uniform(20.0, 80.0, size=20)
    b = a - 1.0 + rng.uniform(-0.2, 0.2, size=20)
    ia, ib = stats.mean_ci(a, seed=0), stats.mean_ci(b, seed=0)
    assert ib.hi > ia.lo  # the unpaired intervals overlap
    d = stats.paired_difference(a, b, seed=0)
    assert -1.2 < d.lo <= d.estimate <= d.hi < -0.8 and d.significant


def test_paired_drops_unpaired_seeds_and_checks_inputs():
    nan = math.nan
    a = [10.0, 11.0, nan, 13.0, 14.0, 15.0, 16.0]
    b = [12.0, nan, 5.0, 15.0, 16.0, 17.0, 18.0]
    d = stats.paired_difference(a, b, seed=0)
    assert (d.n, d.n_seeds) == (5, 7) and d.estimate == pytest.approx(2.0)
    assert d.significant  # 5 pairs, constant +2
    few = stats.paired_difference(a[:4], b[:4], seed=0)  # 2 pairs: excludes zero, not called
    assert few.n == 2 and few.excludes_zero and not few.significant
    assert stats.paired_difference(a[:4], b[:4], seed=0, min_pairs=1).significant
    empty = stats.paired_difference([nan, 1.0], [2.0, nan])
    assert empty.n == 0 and math.isnan(empty.estimate) and not empty.significant
    with pytest.raises(ValueError, match="lengths"):
        stats.paired_difference([1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="confidence"):
        stats.paired_difference([1.0], [1.0], confidence=0.0)
    with pytest.raises(TypeError, match="seed"):
        stats.paired_difference([1.0], [1.0], seed=0.5)
    x = np.random.default_rng(7).normal(size=12)
    y = x + np.random.default_rng(8).normal(size=12)
    assert stats.paired_difference(x, y, seed=3) == stats.paired_difference(x, y, seed=3)
    assert stats.paired_difference(x, y, seed=np.random.default_rng(3)) == stats.paired_difference(
        x, y, seed=3
    )
    assert stats.paired_difference(x, y, seed=3) != stats.paired_difference(x, y, seed=4)
    assert set(d.to_dict()) == {"estimate", "lo", "hi", "n", "n_seeds", "significant"}


def test_paired_success_difference():
    a = [True] * 20
    b = [True, False] * 10  # half the seeds fail
    d = stats.paired_success_difference(a, b, seed=0, n_resamples=4000)
    assert d.estimate == pytest.approx(-0.5) and d.n == 20
    half = 1.959964 * math.sqrt(0.25 / 20)  # binomial standard error of the difference
    assert d.lo == pytest.approx(-0.5 - half, abs=0.06)
    assert d.hi == pytest.approx(-0.5 + half, abs=0.06)
    assert d.significant
    same = stats.paired_success_difference(b, b, seed=0)
    assert (same.estimate, same.lo, same.hi, same.significant) == (0.0, 0.0, 0.0, False)
    # One seed flips each way: mean zero, interval contains zero.
    swap = stats.paired_success_difference(
        [True, False] + [True] * 8, [False, True] + [True] * 8, seed=0
    )
    assert swap.estimate == 0.0 and swap.lo < 0.0 < swap.hi and not swap.significant
