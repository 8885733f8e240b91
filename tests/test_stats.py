"""Report statistics against hand computations, scipy on the same numbers, planted samples and coverage."""

import math

import numpy as np
import pytest
from scipy import stats as sps

from posereg import stats


def ar1(n: int, rho: float, rng) -> np.ndarray:
    """A stationary Gaussian AR(1) series, unit variance: x_t = rho x_(t-1) + sqrt(1 - rho²) e_t."""
    x = np.empty(n)
    x[0] = rng.normal()
    e = rng.normal(size=n) * math.sqrt(1 - rho ** 2)
    for t in range(1, n):
        x[t] = rho * x[t - 1] + e[t]
    return x


def test_t_interval_by_hand():
    # mean 2.5, sample sd sqrt(5/3), t(0.975, 3 dof) = 3.182446 from a t table
    mean, low, high = stats.t_interval([1.0, 2.0, 3.0, 4.0])
    half = 3.182446 * math.sqrt(5 / 3) / 2
    assert mean == 2.5
    assert low == pytest.approx(2.5 - half, abs=1e-5)
    assert high == pytest.approx(2.5 + half, abs=1e-5)
    _, low90, _ = stats.t_interval([1.0, 2.0, 3.0, 4.0], level=0.90)  # t(0.95, 3) = 2.353363
    assert low90 == pytest.approx(2.5 - 2.353363 * math.sqrt(5 / 3) / 2, abs=1e-5)


def test_t_interval_one_value_or_a_failure_has_no_interval():
    mean, low, high = stats.t_interval([7.0])
    assert mean == 7.0 and math.isnan(low) and math.isnan(high)
    mean, low, high = stats.t_interval([1.0, np.inf])
    assert mean == np.inf and math.isnan(low) and math.isnan(high)


def test_ranks_are_scipys_average_ranks_with_failures_on_top():
    x = np.array([3.0, 1.0, np.inf, 3.0, 2.0, np.inf])
    assert list(stats.ranks(x)) == list(sps.rankdata(np.where(np.isinf(x), 1e9, x)))


def test_lag1_by_hand():
    # ranks 1..5 of an increasing series: centred -2..2, sum of products 2*(-1)*... = (-2)(-1)+(-1)0+0*1+1*2 = 4,
    # sum of squares 10
    assert stats.lag1([1.0, 2.0, 3.0, 4.0, 5.0]) == pytest.approx(0.4)
    assert stats.lag1([1.0, 5.0, 1.0, 5.0, 1.0, 5.0]) < 0
    assert stats.lag1(np.ones(10)) == 0.0
    traj = stats.trajectory(np.ones(10))
    assert traj.rho == 0.0 and traj.factor == 1.0 and traj.n_eff == 10


def test_trajectory_factor_is_the_ar1_variance_ratio():
    traj = stats.trajectory(ar1(5000, 0.7, np.random.default_rng(0)))
    assert traj.rho == pytest.approx(0.7, abs=0.03)
    assert traj.factor == pytest.approx(math.sqrt(1.7 / 0.3), rel=0.08)
    assert traj.n_eff == pytest.approx(5000 * 0.3 / 1.7, rel=0.15)
    # negative correlation never narrows an interval
    assert stats.trajectory([0.0, 1.0] * 30).factor == 1.0


def alternating(x: np.ndarray) -> np.ndarray:
    """``x`` reordered low, high, low, high...: a negative lag 1, so the trajectory counts every image."""
    order = np.argsort(x)
    half = (len(x) + 1) // 2
    out = np.empty(len(x), dtype=int)
    out[0::2], out[1::2] = order[:half], order[half:][::-1][: len(x) // 2]
    return x[out]


def test_mean_interval_on_independent_images_is_the_t_interval():
    x = alternating(np.random.default_rng(1).normal(5.0, 2.0, size=40))
    assert stats.trajectory(x).rho == 0.0
    low, high = stats.bootstrap_ci(x, np.mean, lower_bound=None)
    assert (low, high) == pytest.approx(sps.t.interval(0.95, 39, loc=np.mean(x), scale=sps.sem(x)), rel=1e-9)


def test_median_interval_on_independent_images_is_the_sign_test():
    """The textbook sign-test interval: order statistics l and n + 1 - l, l - 1 the largest k with
    P(Binomial(n, 1/2) <= k) <= 0.025 (scipy's binomial, not the incomplete beta the code uses)."""
    for n in (20, 60, 201):
        x = alternating(np.random.default_rng(n).exponential(size=n))
        k = max(k for k in range(n) if sps.binom.cdf(k, n, 0.5) <= 0.025)
        xs = np.sort(x)
        assert stats.bootstrap_ci(x, "median") == (xs[k], xs[n - k - 1])
        assert stats.sign_test_rank(n, 0.95) == pytest.approx(k + 1, abs=1)
        assert math.floor(stats.sign_test_rank(n, 0.95)) == k + 1
    assert stats.sign_test_rank(5.0, 0.95) == 0.0  # 0.5^5 > 0.025: the whole data
    x = np.random.default_rng(0).exponential(size=30)
    assert stats.median_interval(x, 4.0) == (x.min(), x.max())


def test_every_interval_lies_inside_its_datas_range():
    """Issue 37: a widened percentile interval left the data (chance's 1.386 [0.202, 2.94] with every error
    in [0.885, 1.838]; a rotation [38.9, 180] with the largest error 179.7; [0, 3.14] with the smallest
    0.433). A median's interval is between order statistics, a mean's between the smallest and largest
    per-image error, a share's inside [0, 100] and around the count."""
    rng = np.random.default_rng(2)
    for lag in (0.0, 0.7, 0.95):
        for n in (30, 60):
            x = np.exp(0.5 * ar1(n, lag, rng)) + 0.885
            for statistic in ("median", "mean"):
                low, high = stats.bootstrap_ci(x, statistic)
                assert x.min() <= low <= stats.point_statistic(x, statistic) <= high <= x.max(), (lag, n, statistic)
            ok = x <= np.quantile(x, 0.1)
            share, low, high = stats.proportion_ci(ok, errors=x)
            assert share == 100 * ok.mean() and 0 <= low <= share <= high <= 100
    two = np.column_stack([x, 1.1 * x])  # seeds: between the seeds' mean smallest and mean largest errors
    low, high = stats.bootstrap_ci(two, "median")
    assert np.mean(two.min(axis=0)) <= low and high <= np.mean(two.max(axis=0))


def test_coverage_on_a_correlated_trajectory():
    """Bug 7: on AR(1) errors (n = 60, lag 1 0.7) the i.i.d. bootstrap's interval of a median covers about
    0.65; the interval at the effective number of images covers >= 0.93 (tests/test_calibration.py: the grid)."""
    rng = np.random.default_rng(3)
    reps, n, hits = 200, 60, {"default": 0, "iid": 0}
    for i in range(reps):
        x = np.exp(0.5 * ar1(n, 0.7, rng))  # log-normal errors, true median 1
        low, high = stats.bootstrap_ci(x, "median")
        hits["default"] += low <= 1.0 <= high
        (samples,) = stats._resampled([x[:, None]], np.median, 1000, i)
        iid_low, iid_high = np.quantile(samples, [0.025, 0.975])
        hits["iid"] += iid_low <= 1.0 <= iid_high
    cover = {k: v / reps for k, v in hits.items()}
    assert cover["default"] >= 0.93, cover
    assert 0.55 <= cover["iid"] <= 0.75, cover


def test_failures_are_infinite_errors():
    errors = stats.as_errors([1.0, 2.0, 3.0, np.nan, np.inf])
    assert list(errors[3:]) == [np.inf, np.inf]
    assert stats.proportion_ci(errors <= 2.5)[0] == pytest.approx(40.0)  # a failure is outside every threshold
    assert stats.point_statistic(errors, "median") == 3.0  # fewer than half failed: finite
    assert stats.point_statistic([1.0, np.inf, np.inf], "median") == np.inf
    assert stats.point_statistic(errors, "mean") == np.inf
    low, high = stats.bootstrap_ci([1.0, np.inf, np.inf, np.inf], "median")
    assert high == np.inf and low == 1.0  # between the order statistics
    assert stats.bootstrap_ci([1.0, 2.0, np.inf], "mean") == (np.inf, np.inf)


def test_difference_of_two_failures_is_zero():
    assert list(stats.difference([np.inf, np.inf, 1.0], [np.inf, 2.0, np.inf])) == [0.0, np.inf, -np.inf]


def test_proportion_interval_is_clopper_pearson_and_never_collapses():
    """Bug 5: 0 of 60 independent images is [0, 5.96] %, not [0, 0]; 100 % likewise."""
    share, low, high = stats.proportion_ci(np.zeros(60, dtype=bool))
    assert (share, low) == (0.0, 0.0) and high == pytest.approx(5.96, abs=0.005)
    share, low, high = stats.proportion_ci(np.ones(60, dtype=bool))
    assert (share, high) == (100.0, 100.0) and low == pytest.approx(100 - 5.96, abs=0.005)
    ok = np.array([True, False, False, False, False] * 12)  # 12 of 60, negatively correlated: n_eff = 60
    exact = sps.binomtest(12, 60).proportion_ci(0.95, method="exact")
    assert stats.proportion_ci(ok) == pytest.approx((20.0, 100 * exact.low, 100 * exact.high))
    # the same share in runs of 5 consecutive frames counts fewer independent images: a wider interval
    runs = np.repeat([True, False, False, False, False] * 12, 1).reshape(12, 5).T.ravel()
    assert np.mean(runs) == 0.2
    _, low_runs, high_runs = stats.proportion_ci(runs)
    assert high_runs - low_runs > 100 * (exact.high - exact.low)


def test_mean_comparison_on_independent_images_is_the_paired_t_test():
    rng = np.random.default_rng(4)
    a = rng.normal(1.0, 1.0, size=400)
    b = a + rng.normal(0.1, 0.5, size=400)
    got = stats.compare(a, b, "mean", n_resamples=4000)
    assert got.trajectory.factor == pytest.approx(1.0, abs=0.1)
    assert got.difference == pytest.approx(np.mean(a - b))
    assert got.se == pytest.approx(np.std(a - b, ddof=1) / 20, rel=0.1)
    assert got.p_two_sided() == pytest.approx(sps.ttest_rel(a, b).pvalue, rel=0.5, abs=1e-4)


def test_interval_and_p_come_from_one_estimand():
    """Bug 1: a is slightly better on the 60 % of images with low errors and much worse on the rest. The
    difference of medians is -0.15 (a's median is lower), while per image a is worse (a Wilcoxon says so).
    The old verdict read the interval of one and the p of the other; now both are the medians'."""
    rng = np.random.default_rng(5)
    b = np.sort(rng.uniform(1.0, 2.0, size=200))
    a = np.where(np.arange(200) < 120, b - 0.15, b + 3.0)
    rng.shuffle(order := np.arange(200))
    a, b = a[order], b[order]
    assert sps.wilcoxon(a, b, alternative="greater").pvalue < 1e-3  # per image a is worse
    c = stats.compare(a, b, "median")
    assert c.difference == pytest.approx(np.median(a) - np.median(b))
    low, high = c.interval()
    assert high < 0 and c.p_two_sided() < 0.05
    for level in (0.9, 0.95, 0.99):  # the interval excludes 0 exactly when p < 1 - level
        low, high = c.interval(level)
        assert (high < 0) == (c.p_two_sided() < 1 - level)
    t = stats.claim_test(c, "better", margin=0.01)
    assert stats.verdict(c, "better", t, t.p, family=1, alpha=0.05) == "supported"  # a's median is the lower, significantly


def test_one_estimand_cannot_be_significant_with_an_interval_across_zero():
    rng = np.random.default_rng(6)
    b = rng.exponential(size=80)
    a = b + rng.normal(0, 0.3, size=80)
    c = stats.compare(a, b, "median")
    low, high = c.interval()
    assert (low < 0 < high) == (c.p_two_sided() >= 0.05)


def test_shared_failures_neither_hide_nor_invent_a_difference():
    """Bug 2: one image both failed left out of a mean comparison, not counted as a difference of 0."""
    rng = np.random.default_rng(7)
    b = rng.uniform(1.0, 2.0, size=60)
    a = b - 0.032 + rng.normal(0, 0.005, size=60)
    a[5] = b[5] = np.inf
    kept_a, kept_b, left_out = stats.paired_complete(a, b)
    assert left_out == 1 and len(kept_a) == 59
    c = stats.compare(kept_a, kept_b, "mean")
    low, high = c.interval()
    assert c.difference == pytest.approx(-0.032, abs=0.003) and low < -0.028 and high < -0.028
    assert np.isfinite(c.p_two_sided()) and c.p_two_sided() < 1e-6
    a[7], b[9] = np.inf, np.inf  # failures on different images: still a finite comparison of the rest
    kept_a, kept_b, left_out = stats.paired_complete(a, b)
    assert left_out == 3 and np.all(np.isfinite(stats.compare(kept_a, kept_b, "mean").interval()))


def test_seeds_count_through_the_per_seed_differences():
    """Bug 3: the seeds' part is the spread of the per-seed differences; with no image part (a is b shifted
    by a constant per seed) the test is the one-sample t-test of those differences, p finite."""
    rng = np.random.default_rng(8)
    b = rng.exponential(size=(50, 4))
    shifts = np.array([-0.30, -0.10, -0.25, -0.05])
    c = stats.compare(b + shifts, b, "median")
    assert c.se_images == pytest.approx(0.0, abs=1e-12) and c.df == pytest.approx(3)
    assert c.difference == pytest.approx(np.mean(shifts))
    assert c.p_two_sided() == pytest.approx(sps.ttest_1samp(shifts, 0.0).pvalue, rel=1e-6)
    low, high = c.interval()
    half = 3.182446 * np.std(shifts, ddof=1) / 2
    assert (low, high) == pytest.approx((np.mean(shifts) - half, np.mean(shifts) + half), abs=1e-5)


def test_several_seeds_share_the_image_resamples():
    rng = np.random.default_rng(9)
    a = rng.exponential(size=(50, 3))
    got = stats.compare(a, a[:, ::-1].copy(), "median", n_resamples=200, paired_seeds=False)
    assert got.difference == pytest.approx(0.0, abs=1e-12) and got.se_images == pytest.approx(0.0, abs=1e-12)
    assert stats.point_statistic(a, "median") == pytest.approx(np.mean(np.median(a, axis=0)))


def test_holm_by_hand():
    # sorted 0.01, 0.03, 0.04: x3 = 0.03, x2 = 0.06, x1 = 0.04 -> running max 0.06
    got = stats.holm([0.01, 0.04, 0.03, math.nan])
    assert got[:3] == pytest.approx([0.03, 0.06, 0.06]) and math.isnan(got[3])
    assert stats.holm([0.5, 0.9]) == pytest.approx([1.0, 1.0])


def test_kinds_and_their_verdicts():
    rng = np.random.default_rng(10)
    x = rng.exponential(size=200) + 1.0
    same = stats.compare(x, x.copy(), "median")
    margin = 0.1 * np.median(x)
    for kind, expected in (("better", "not supported"), ("tie", "supported"), ("no_worse", "supported")):
        t = stats.claim_test(same, kind, margin)
        assert stats.verdict(same, kind, t, t.p, family=5, alpha=0.05) == expected, kind
    worse = stats.compare(x * 1.5, x, "median")  # a 50 % worse
    for kind, expected in (("better", "reversed"), ("tie", "not supported"), ("no_worse", "reversed")):
        t = stats.claim_test(worse, kind, margin)
        assert stats.verdict(worse, kind, t, t.p, family=5, alpha=0.05) == expected, kind
    better = stats.compare(x * 0.5, x, "median")
    t = stats.claim_test(better, "better", margin)
    assert stats.verdict(better, "better", t, t.p, family=5, alpha=0.05) == "supported"
    # higher is better ("% within"): a larger statistic of a is the better
    t = stats.claim_test(worse, "better", margin, expected_sign=+1)
    assert stats.verdict(worse, "better", t, t.p, family=1, alpha=0.05, expected_sign=+1) == "supported"
    assert stats.verdict(worse, "better", t, math.nan, family=1, alpha=0.05) == "inconclusive"
    with pytest.raises(ValueError):
        stats.claim_test(same, "bigger", margin)


def test_holm_adjusted_p_decides_the_verdict():
    rng = np.random.default_rng(11)
    x = rng.exponential(size=100) + 1.0
    c = stats.compare(x * 0.97 + rng.normal(0, 0.02, 100), x, "median")
    t = stats.claim_test(c, "better", 0.1 * np.median(x))
    assert t.p < 0.05
    assert stats.verdict(c, "better", t, t.p, family=1, alpha=0.05) == "supported"
    assert stats.verdict(c, "better", t, min(1.0, 30 * t.p), family=30, alpha=0.05) != "supported"


def test_minimum_detectable_effect_by_hand():
    c = stats.Comparison(0.0, 1.0, math.inf, 1.0, 0.0, 100, (1, 1), stats.trajectory(np.arange(100.0)))
    # (z_0.975 + z_0.8) * se = 1.959964 + 0.841621
    assert c.mde(0.05) == pytest.approx(2.801585, abs=1e-5)
    assert c.mde(0.05 / 10) > c.mde(0.05)


def test_an_interval_stays_inside_what_the_difference_can_be_on_the_data():
    """A ratio to chance over three seeds that disagree wildly (one barely learned): its t interval on the log
    scale reaches past any ratio these errors allow; it is cut to [mean of a's least / chance's most, mean of
    a's most / chance's least], and the estimate stays inside."""
    rng = np.random.default_rng(0)
    chance = rng.uniform(0.8, 1.2, size=(60, 1))
    a = np.column_stack([rng.uniform(0.01, 0.02, 60), rng.uniform(0.01, 0.02, 60), rng.uniform(0.5, 0.9, 60)])
    c = stats.compare(a, chance, "median", transform=np.log, n_resamples=400)
    low, high = (float(np.exp(v)) for v in c.interval())
    floor = np.mean(a.min(axis=0)) / chance.max()
    ceiling = np.mean(a.max(axis=0)) / chance.min()
    raw_half = c.quantile(0.975) * c.se
    assert np.exp(c.difference + raw_half) > ceiling  # the t interval alone would leave the data's range
    assert high == pytest.approx(ceiling) and low >= floor - 1e-12
    assert low <= np.exp(c.difference) <= high
    shares = stats.compare(a, chance, stats.within(0.015), n_resamples=200)  # a share's difference: within +-100 pp
    assert shares.bounds == (-100.0, 100.0) and -100.0 <= shares.interval()[0] <= shares.interval()[1] <= 100.0
