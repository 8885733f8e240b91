"""Report statistics against hand computations, scipy on the same numbers, and planted samples."""

import math

import numpy as np
import pytest
from scipy import stats as sps

from posereg import stats


def test_t_interval_by_hand():
    # mean 2.5, sample sd sqrt(5/3), t(0.975, 3 dof) = 3.182446 from a t table
    mean, low, high = stats.t_interval([1.0, 2.0, 3.0, 4.0])
    half = 3.182446 * math.sqrt(5 / 3) / 2
    assert mean == 2.5
    assert low == pytest.approx(2.5 - half, abs=1e-5)
    assert high == pytest.approx(2.5 + half, abs=1e-5)
    # 90%: t(0.95, 3) = 2.353363
    _, low90, _ = stats.t_interval([1.0, 2.0, 3.0, 4.0], level=0.90)
    assert low90 == pytest.approx(2.5 - 2.353363 * math.sqrt(5 / 3) / 2, abs=1e-5)


def test_t_interval_one_value_or_a_failure_has_no_interval():
    mean, low, high = stats.t_interval([7.0])
    assert mean == 7.0 and math.isnan(low) and math.isnan(high)
    mean, low, high = stats.t_interval([1.0, np.inf])
    assert mean == np.inf and math.isnan(low) and math.isnan(high)


def test_bootstrap_interval_of_the_mean_covers_the_true_mean():
    rng = np.random.default_rng(1)
    covered = 0
    for i in range(200):
        sample = rng.normal(5.0, 2.0, size=40)
        low, high = stats.bootstrap_ci(sample, np.mean, n_resamples=400, seed=i)
        assert low < np.mean(sample) < high
        covered += low <= 5.0 <= high
    assert 0.90 <= covered / 200 <= 0.99


def test_bootstrap_is_reproducible_and_named_statistics_match_callables():
    x = np.random.default_rng(2).exponential(size=100)
    assert stats.bootstrap_ci(x, "median", seed=3) == stats.bootstrap_ci(x, np.median, seed=3)
    assert stats.bootstrap_ci(x, "median", seed=3) != stats.bootstrap_ci(x, "median", seed=4)


def test_failures_are_infinite_errors():
    errors = stats.as_errors([1.0, 2.0, 3.0, np.nan, np.inf])
    assert list(errors[3:]) == [np.inf, np.inf]
    assert stats.within(2.5)(errors) == pytest.approx(40.0)  # a failure is outside every threshold
    assert stats.point_statistic(errors, "median") == 3.0  # fewer than half failed: finite
    assert stats.point_statistic([1.0, np.inf, np.inf], "median") == np.inf
    assert stats.point_statistic(errors, "mean") == np.inf
    # a bootstrap over mostly-failed images gives inf ends, never NaN
    low, high = stats.bootstrap_ci([1.0, np.inf, np.inf, np.inf], "median", n_resamples=200)
    assert high == np.inf and not math.isnan(low)


def test_difference_of_two_failures_is_zero():
    assert list(stats.difference([np.inf, np.inf, 1.0], [np.inf, 2.0, np.inf])) == [0.0, np.inf, -np.inf]


def test_wilcoxon_p_is_scipys_on_the_same_differences():
    rng = np.random.default_rng(4)
    a, b = rng.exponential(size=80), rng.exponential(size=80) + 0.1
    got = stats.paired_difference(a, b, n_resamples=200)
    assert got.p_value == pytest.approx(sps.wilcoxon(a - b).pvalue, rel=1e-12)
    assert got.difference == pytest.approx(np.median(a) - np.median(b))
    assert got.n == 80 and got.test == "wilcoxon over images"


def test_wilcoxon_ranks_one_failure_above_every_finite_difference_and_drops_two():
    rng = np.random.default_rng(5)
    a, b = rng.exponential(size=30), rng.exponential(size=30)
    a_fail, b_fail = a.copy(), b.copy()
    a_fail[0] = np.inf  # only a failed image 0: the largest positive difference
    b_fail[1] = a_fail[1] = np.inf  # both failed image 1: a tie, dropped
    d = a - b
    d[0] = 1e6
    d = np.delete(d, 1)
    assert stats.wilcoxon_p(stats.difference(a_fail, b_fail)) == pytest.approx(sps.wilcoxon(d).pvalue, rel=1e-12)
    assert stats.wilcoxon_p(np.zeros(10)) == 1.0


def test_planted_large_difference_is_supported_and_its_swap_reversed():
    rng = np.random.default_rng(6)
    good = rng.exponential(1.0, size=300)
    bad = good + 1.0 + rng.exponential(0.5, size=300)
    ab = stats.paired_difference(good, bad, n_resamples=500)
    assert ab.high < 0 and ab.p_value < 1e-6
    assert stats.verdict(ab.low, ab.high, ab.p_value, expected_sign=-1) == "supported"
    ba = stats.paired_difference(bad, good, n_resamples=500)
    assert stats.verdict(ba.low, ba.high, ba.p_value, expected_sign=-1) == "reversed"
    # the same data as a "% within 1" figure, where higher is better
    within = stats.paired_difference(good, bad, metric=stats.within(1.0), n_resamples=500)
    assert within.low > 0
    assert stats.verdict(within.low, within.high, within.p_value, expected_sign=+1) == "supported"


def test_identical_methods_are_not_supported_with_a_margin_and_inconclusive_without():
    x = np.random.default_rng(7).exponential(size=100)
    same = stats.paired_difference(x, x.copy(), n_resamples=300)
    assert (same.difference, same.low, same.high, same.p_value) == (0.0, 0.0, 0.0, 1.0)
    assert stats.verdict(same.low, same.high, same.p_value, -1, margin=0.05) == "not supported"
    assert stats.verdict(same.low, same.high, same.p_value, -1) == "inconclusive"


def test_verdict_rule():
    assert stats.verdict(-2.0, -1.0, 0.01, -1) == "supported"
    assert stats.verdict(-2.0, -1.0, 0.20, -1) == "inconclusive"  # interval and test disagree
    assert stats.verdict(1.0, 2.0, 0.01, +1) == "supported"
    assert stats.verdict(1.0, 2.0, 0.01, -1) == "reversed"
    assert stats.verdict(-0.1, 0.1, 0.5, -1, margin=0.2) == "not supported"
    assert stats.verdict(-0.3, 0.1, 0.5, -1, margin=0.2) == "inconclusive"  # too wide to rule out an effect
    assert stats.verdict(math.nan, math.nan, math.nan, -1, margin=1.0) == "inconclusive"
    with pytest.raises(ValueError):
        stats.verdict(-1.0, 1.0, 0.5, 0)


def test_seeds_are_compared_by_a_paired_t_test():
    a, b = np.array([1.0, 1.3, 0.9, 1.2]), np.array([1.5, 1.6, 1.4, 1.9])
    got = stats.paired_over_seeds(a, b)
    d = a - b
    half = 3.182446 * np.std(d, ddof=1) / 2  # t(0.975, 3 dof), sqrt(4) seeds
    assert got.difference == pytest.approx(np.mean(d))
    assert (got.low, got.high) == pytest.approx((np.mean(d) - half, np.mean(d) + half), abs=1e-5)
    assert got.p_value == pytest.approx(sps.ttest_rel(a, b).pvalue)
    assert got.test == "paired t over seeds" and got.n == 4
    assert stats.paired_over_seeds([1.0, 2.0], [1.0, 2.0]).p_value == 1.0
    one = stats.paired_over_seeds([1.0], [2.0])
    assert one.difference == -1.0 and math.isnan(one.low) and math.isnan(one.p_value)


def test_several_seeds_share_the_image_resamples():
    rng = np.random.default_rng(8)
    a = rng.exponential(size=(50, 3))
    got = stats.paired_difference(a, a[:, ::-1].copy(), n_resamples=200)  # the same seeds, in another order
    assert (got.difference, got.low, got.high) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    assert stats.point_statistic(a, "median") == pytest.approx(np.mean(np.median(a, axis=0)))
