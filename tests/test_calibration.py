"""Issue 37: every interval the report prints covers at its level on planted correlated errors, lies inside its
data's range, the family of 24 claims holds its signed false verdicts at 5 %, and power is >= 0.8 at twice the
reported detectable difference. The planted data and the full grid are bench/calibration.py's (its table is in
docs/claims.md); here fewer replicates, pooled where one cell's would be too few to mean anything."""

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as sps

from posereg import stats

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def cal():
    spec = importlib.util.spec_from_file_location("calibration", ROOT / "bench" / "calibration.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["calibration"] = module
    spec.loader.exec_module(module)
    yield module
    sys.modules.pop("calibration", None)


def test_wilson_interval_is_scipys(cal):
    got = cal.wilson(7, 120)
    ci = sps.binomtest(7, 120).proportion_ci(0.95, method="wilson")
    assert got == pytest.approx((ci.low, ci.high), abs=1e-9)


def test_planted_truths_are_right(cal):
    """The closed-form truths the coverage is scored against, checked on one long planted series."""
    rng = np.random.default_rng(0)
    z = cal.ar1(rng, (200_000,), 0.7)
    assert np.std(z) == pytest.approx(1.0, abs=0.02) and stats.lag1(z) == pytest.approx(0.68, abs=0.02)
    x, u = cal.log_errors(rng, z, 1, 0.7, 0.0)
    e = np.exp(x[:, 0])
    assert np.median(e) == pytest.approx(cal._median_truth(0.0, u), rel=0.02)
    assert np.mean(e) == pytest.approx(cal._mean_truth(0.0, u), rel=0.02)
    level = cal.SIGMA * sps.norm.ppf(0.1)
    assert 100 * np.mean(x[:, 0] <= level) == pytest.approx(cal._share_truth(level, 0.0, u), abs=0.5)


SINGLE = ("median", "mean", "within 50%", "within 10%")


@pytest.mark.parametrize("name", SINGLE)
def test_one_methods_intervals_cover_over_the_grid_inside_the_data(cal, name):
    """Every cell of lag 0-0.95 x n 60, 200 x k 1, 3, 5 at 60 replicates: pooled coverage >= 0.93, no cell
    below 0.85 (before: 0.59-0.68 at lag 0.95), and where the truth itself can lie outside the data's range
    (lag 0.95, n = 60), no more than 0.06 under that ceiling; every interval inside its data's range."""
    hits = total = 0
    for n in cal.SIZES:
        for k in cal.SEEDS:
            for lag in cal.LAGS:
                cover, inside, ceiling = cal.coverage(name, n, k, lag, 60)
                assert inside == 1.0, (n, k, lag)
                assert cover >= min(0.85, ceiling - 0.06), (n, k, lag, cover, ceiling)
                hits, total = hits + cover * 60, total + 60
    assert hits / total >= 0.93, hits / total


PAIRED = {"median a-b": ("median", {}), "mean a-b": ("mean", {}), "within a-b 10%": ("within", {"share": 0.1}),
          "within a-b 50%": ("within", {"share": 0.5}), "ratio to chance": ("ratio", {})}


@pytest.mark.parametrize("name", PAIRED)
def test_comparisons_cover_over_the_grid(cal, name):
    """Paired differences (medians, means, shares) and ratios to chance, n = 60 at every lag and k, 24
    replicates a cell (200 resamples): pooled coverage >= 0.93, no cell below 0.75 (before: 0.53 for a
    share at lag 0.95, 0.61 for a mean); the 90 % interval a one-sided test reads covers >= 0.88."""
    kind, kw = PAIRED[name]
    hits, total, cells = 0, 0, []
    for k in cal.SEEDS:
        for lag in cal.LAGS:
            rng = np.random.default_rng([7, k, int(100 * lag), list(PAIRED).index(name)])
            got = [cal.paired(kind, rng, 60, k, lag, n_resamples=200, **kw) for _ in range(24)]
            cover = np.mean([g[0] for g in got])
            cells.append((k, lag, cover))
            hits, total = hits + 24 * cover, total + 24
    assert hits / total >= 0.93, cells
    assert min(c for _, _, c in cells) >= 0.75, cells
    if name == "median a-b":
        rng = np.random.default_rng(11)
        one_sided = np.mean([cal.paired("median", rng, 60, 3, lag, level=0.90, n_resamples=200)[0]
                             for lag in cal.LAGS for _ in range(30)])
        assert one_sided >= 0.88, one_sided


def test_three_seeds_that_happen_to_agree_do_not_narrow_the_test(cal):
    """Null claims where the seeds are most of the variance (k = 3, n = 200, lag 0): p < 0.05 in at most 6.5 %
    of 400 and p < 0.01 in at most 2.5 %. Before (the runs' own noise counted in both parts, Satterthwaite's df
    read off the estimated parts): 7.75 % and 4.0 %, and the 90 % interval covered 0.887 over 4000."""
    rng = np.random.default_rng(31)
    p = np.array([cal.comparison("median", rng, 200, 3, 0.0, n_resamples=200)[0].p_two_sided() for _ in range(400)])
    assert np.mean(p < 0.05) <= 0.065 and np.mean(p < 0.01) <= 0.025, (np.mean(p < 0.05), np.mean(p < 0.01))


def test_degrees_of_freedom_are_satterthwaites_at_the_seeds_upper_bound():
    bound = 0.02 * 2 / sps.chi2.ppf(0.05, 2)  # k = 3: the seeds' variance 0.02 at its one-sided 95 % bound
    want = (0.01 + bound) ** 2 / (0.01 ** 2 / 50 + bound ** 2 / 2)
    assert stats.degrees_of_freedom(0.01, 50, 0.02, 2) == pytest.approx(want)
    assert 40 < stats.degrees_of_freedom(1.0, 50, 1e-4, 2) <= 52  # the images' part outweighs: near its own df
    assert stats.degrees_of_freedom(0.0, 50, 0.02, 2) == pytest.approx(2)  # the seeds alone: theirs
    assert stats.degrees_of_freedom(0.01, 50, 0.0, 2) == pytest.approx(50)


def test_the_runs_own_noise_is_counted_once(cal):
    """Each seed's resampled statistic = a common part (variance 4) + its run's own (variance 1, independent
    between seeds): the run part of the seeds' mean is 1 / k, whatever the common part."""
    rng = np.random.default_rng(5)
    common = rng.normal(0, 2.0, size=(20_000, 1))
    boot = common + rng.normal(0, 1.0, size=(20_000, 4))
    assert stats._run_part(boot) == pytest.approx(1.0 / 4, rel=0.05)
    assert stats._run_part(common) == 0.0
    assert stats._run_part(np.full((100, 3), np.inf)) == 0.0  # a failure everywhere: nothing to split


def test_family_of_24_holds_signed_false_verdicts_at_5_percent(cal, capsys):
    """Null families of m = 24 "better" claims, k = 3, n = 60, lag 0.7 (the issue measured 0.055 [0.031, 0.096]).
    60 families here (bench/calibration.py runs 2000 and prints its bounds): at most 3 with a signed false
    verdict, and the Wilson interval's lower end under 0.05."""
    rng = np.random.default_rng(21)
    families = 60
    bad = sum(any(v in ("supported", "reversed") for v in cal.family_verdicts(rng, 24, 3, 60, 0.7, n_resamples=100))
              for _ in range(families))
    low, high = cal.wilson(bad, families)
    with capsys.disabled():
        print(f"\nFWER m = 24: {bad} / {families} = {bad / families:.3f} [95 % Monte Carlo {low:.3f}, {high:.3f}]")
    assert bad <= 3 and low < 0.05


def test_power_at_twice_the_reported_detectable_difference(cal):
    """A median claim (k = 5, n = 200, lag 0.5) whose true difference is twice the median MDE the report prints
    (at alpha, 80 % power) is supported in >= 0.8 of draws. (At k = 3, n = 60, lag 0.7 and alpha / 24 the MDE
    is 1.5 x the median itself: nothing that large can be planted; the protocols' issue.)"""
    mde, power = cal.mde_and_power(40)
    assert 0 < mde < 0.5 and power >= 0.8, (mde, power)


def test_a_seed_both_methods_failed_defines_no_difference():
    """Issue 37: with a seed that failed everywhere the difference was 0 with p = 1 while the seeds' variance
    came from the per-seed differences (-0.02, -0.02, 0). Now no number: NaN, no p, an unbounded interval."""
    rng = np.random.default_rng(1)
    b = rng.uniform(1.0, 2.0, size=(40, 3))
    a = b - 0.02
    a[:, 2] = b[:, 2] = np.inf
    c = stats.compare(a, b, "median", n_resamples=200)
    assert math.isnan(c.difference) and math.isnan(c.p_two_sided()) and c.interval() == (-math.inf, math.inf)
    t = stats.claim_test(c, "better", 0.01)
    assert stats.verdict(c, "better", t, stats.holm([t.p])[0], 1, 0.05) == "inconclusive"


def test_a_mean_comparison_leaves_out_shared_failures_itself():
    """Issue 37: compare(..., "mean") on raw errors with a shared failure returned 0 (inf - inf); it now compares
    the images both scored, as the claims layer did, and counts the rest."""
    rng = np.random.default_rng(7)
    b = rng.uniform(1.0, 2.0, size=60)
    a = b - 0.032 + rng.normal(0, 0.005, size=60)
    a[5] = b[5] = np.inf
    c = stats.compare(a, b, "mean", n_resamples=500)
    assert c.left_out == 1 and c.difference == pytest.approx(np.mean(a[np.isfinite(a)] - b[np.isfinite(b)]))
    assert c.interval()[1] < 0
    with pytest.raises(ValueError, match="no image that both methods scored"):
        stats.compare([np.inf, 1.0], [2.0, np.inf], "mean")


def test_share_difference_is_paired_and_never_collapses():
    """A "% within" claim's estimand is a's share minus b's on the same images (percentage points); where no
    image is inside for either method the interval is not [0, 0]."""
    rng = np.random.default_rng(3)
    b = rng.uniform(0.0, 4.0, size=80)
    a = b * 0.5
    c = stats.compare(a, b, stats.within(1.0), n_resamples=500)
    assert c.difference == pytest.approx(100 * (np.mean(a <= 1.0) - np.mean(b <= 1.0)))
    assert c.interval()[0] > 0  # a's share is higher: better
    none = stats.compare(b + 10, b + 20, stats.within(1.0), n_resamples=200)
    low, high = none.interval()
    assert none.difference == 0 and low < -1 and high > 1
    assert none.se_images == pytest.approx(stats.share_floor(none.trajectory.n_eff))


def test_images_degrees_of_freedom_shrink_with_correlation_but_stay_bounded():
    """The images' part gets n (1 - rho^2) / (1 + rho^2) degrees of freedom (>= 2): fewer as the lag grows, and
    at the lag cap on 60 images still a t quantile of a few, not n_eff - 1's 12.7 (issue 37, and the ratio to
    chance of [3.6e-7, 2.0e5] it gave on the turntable's grid)."""
    dfs = [stats.image_df(stats.Trajectory(60, rho, rho)) for rho in (0.0, 0.5, 0.7, 0.9, stats.MAX_RHO)]
    assert dfs == sorted(dfs, reverse=True) and dfs[0] == 60
    assert dfs[-1] == pytest.approx(60 * (1 - 0.95 ** 2) / (1 + 0.95 ** 2))
    assert sps.t.ppf(0.975, dfs[-1]) < 3.2
    capped = stats.Trajectory(60, 0.95, stats.MAX_RHO)
    assert capped.spread_correction == pytest.approx(capped.n_eff / (capped.n_eff - 1)) and capped.spread_correction < 3
    tiny = stats.Trajectory(30, 0.95, stats.MAX_RHO)  # n_eff 0.77: widened, finite
    assert tiny.spread_correction == pytest.approx(2 * tiny.n_eff)
