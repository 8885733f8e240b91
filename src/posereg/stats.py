"""Uncertainty for the report: intervals that count the trajectory and the training seeds, tests, verdicts.

Two sources of variation make a number on our test split uncertain, and every interval counts both:

- **Test images.** They come from one trajectory: neighbouring test frames look alike and their errors
  are correlated (lag-1 autocorrelation 0.5-0.8 on our captures). An i.i.d. bootstrap over such images
  covers 62-80 % instead of 95 %. Every interval here counts the images as ``n_eff = n / f**2``
  effectively independent ones, ``f = sqrt((1 + rho) / (1 - rho))`` the AR(1) factor and ``rho`` the
  lag-1 autocorrelation of ranks in capture order, corrected upwards for its bias (:func:`trajectory`):
  one method's median gets the sign test's order statistics at n_eff, its mean a t interval cut to the
  data, a "% within" figure Clopper-Pearson at the n_eff of the errors it thresholds (all inside the
  range the statistic can take on the data); a comparison the bootstrap over images (indices resampled
  jointly for every method and seed, resampling seed fixed) with its variance widened by f**2 and
  n_eff / (n_eff - 1). Measured on planted AR(1) errors at lag 0-0.95, n 60 and 200, 1-5 seeds
  (bench/calibration.py, docs/claims.md), each covers >= 0.92, >= 0.93 but where the data's own range
  cannot (lag 0.95, n = 60).
- **Training seeds.** With k >= 2 training seeds, the spread of the per-seed statistic over seeds
  (on the same images) adds its variance / k (:func:`compare`): an equivalent of a two-level (seeds,
  then images) model. That spread holds each run's own noise on the images, so the images' part keeps
  only what the images share across seeds; Satterthwaite's degrees of freedom, with the seeds' variance
  at its upper bound (:func:`degrees_of_freedom`), so that 3 seeds give a fittingly wide interval. With
  one seed, training variation is unmeasured: a comparison involving a trained method is then
  descriptive only (:mod:`posereg.claims`).

A comparison's estimand is the difference of the two methods' statistics (median, mean, or "% within"),
each the mean over seeds of the per-seed statistic; its interval and its p-values are from one normal
(t) approximation with the standard error above, so they cannot disagree: the 95 % interval excludes 0
exactly when the two-sided p is under 0.05 (save where even the data's range excludes 0: the interval is
cut to what the difference can be on the data, :attr:`Comparison.bounds`). "% within" figures of one
method get a Clopper-Pearson interval on the effective number of images (never collapsing at 0 % or
100 %); a difference of shares a standard error no smaller than :func:`share_floor`.

Failed images. A failure (inf or NaN error) is the worst error: a median over errors with failures is
finite while fewer than half failed; "% within" counts it outside. A mean has no value with a failure
in it: a mean comparison is over the images both methods scored (:func:`paired_complete`, in
:func:`compare` itself; ``left_out`` counts the rest). Where both statistics of a resample are the same
infinity, the resample's difference is 0 (no evidence either way); where both are infinite on the data
itself (a seed that failed everywhere), the difference is NaN: no p, no verdict.

Claims (:func:`verdict`) are judged on the Holm-adjusted p (:func:`holm`) over the family of claims of
one run; a secondary conclusion (a tie where a difference was claimed, a contradiction of a tie or a
non-inferiority claim) only at Bonferroni's level alpha / m, the strictest of Holm's.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Callable

import numpy as np


def _scipy_stats():
    # Imported where a quantile or a test is needed: scipy.stats takes 1.3-1.7 s to import.
    from scipy import stats

    return stats


# A statistic reduces one axis of an error array, like ``np.median(x, axis=1)``: ``statistic(x, axis=k)``.
Statistic = Callable[..., np.ndarray]

STATISTICS: dict[str, Statistic] = {"median": np.median, "mean": np.mean}

# Resamples are drawn in blocks so that (block, images, seeds) stays near this many values in memory.
_BLOCK_VALUES = 4_000_000
RESAMPLES = 2000  # bootstrap resamples of the test images behind every interval; resampling seed 0
MAX_RHO = 0.95  # the autocorrelation used at most: f = 6.2, an image counts 1/39


def as_errors(values) -> np.ndarray:
    """Errors as float64 with every non-finite value (a failed image: inf or NaN) set to +inf."""
    x = np.array(values, dtype=np.float64)
    x[~np.isfinite(x)] = np.inf
    return x


def resolve_statistic(statistic: str | Statistic) -> Statistic:
    if callable(statistic):
        return statistic
    if statistic not in STATISTICS:
        raise ValueError(f"statistic: expected one of {sorted(STATISTICS)} or a callable, got {statistic!r}")
    return STATISTICS[statistic]


def difference(a, b) -> np.ndarray:
    """a - b, elementwise, with 0 where both are the same infinity (both failed), instead of NaN."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        return np.where(a == b, 0.0, a - b)


def _check_level(level: float) -> None:
    if not 0.0 < level < 1.0:
        raise ValueError(f"level: expected a number in (0, 1), got {level!r}")


def _as_columns(values) -> np.ndarray:
    """(n_images,) or (n_images, n_seeds) errors as a (n_images, n_seeds) array of errors."""
    x = as_errors(values)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] == 0 or x.shape[1] == 0:
        raise ValueError(f"expected errors of shape (n_images,) or (n_images, n_seeds), got shape {x.shape}")
    return x


# --- the trajectory: how correlated neighbouring test images are ---------------------------------------------


def ranks(x) -> np.ndarray:
    """Average ranks (1..n) of ``x``; inf ranks above every number, ties share their mean rank."""
    x = np.asarray(x, dtype=np.float64)
    _, inverse, counts = np.unique(x, return_inverse=True, return_counts=True)
    upper = np.cumsum(counts)
    return ((upper - (counts - 1) / 2.0)[inverse]).astype(np.float64)


def lag1(series) -> float:
    """Lag-1 autocorrelation of the ranks of ``series`` (in capture order); 0 for a constant series.

    Ranks make it robust to a few huge errors and defined with failures (inf) in the series.
    """
    r = ranks(np.asarray(series, dtype=np.float64).ravel())
    if r.size < 3:
        return 0.0
    r = r - r.mean()
    denom = float(np.sum(r * r))
    return 0.0 if denom == 0 else float(np.sum(r[1:] * r[:-1]) / denom)


@dataclass(frozen=True)
class Trajectory:
    """The correlation of a series of per-image values in capture order, as it widens an interval."""

    n: int
    lag1: float  # measured (ranks), as reported in metrics.json
    rho: float  # used: lag1 corrected for its small-sample bias, clipped to [0, MAX_RHO]

    @property
    def factor(self) -> float:
        """The standard error's widening, sqrt((1 + rho) / (1 - rho))."""
        return math.sqrt((1.0 + self.rho) / (1.0 - self.rho))

    @property
    def n_eff(self) -> float:
        """Effectively independent images: n / factor**2."""
        return self.n / self.factor ** 2

    @property
    def spread_correction(self) -> float:
        """What a variance measured about the sample's own mean (the bootstrap's, a standard deviation with
        ddof 0) is short of: a correlated series strays less from its own mean than from the true one, by
        1 - 1 / n_eff (for independent images Bessel's n / (n - 1)). Held at most 2 n_eff below n_eff = 1.5,
        where the images barely measure a spread at all, so that an interval widens there but stays finite."""
        return self.n_eff / max(self.n_eff - 1.0, 0.5)


def trajectory(series) -> Trajectory:
    """:class:`Trajectory` of ``series``: its rank lag-1 autocorrelation, corrected upwards for the interval.

    The lag-1 estimate of an AR(1) series is biased low, by about (1 + 3 rho) / n for a Pearson lag 1
    (Kendall 1954), more for ranks and short series: measured on Gaussian AR(1) series
    (bench/calibration.py), the rank lag 1 falls short by 0.07-0.12 at n = 60 and 0.03-0.04 at n = 200 over
    rho 0.5-0.95. The correction adds (2 + 8 r) / n, about that bias, and half the estimate's standard error
    sqrt((1 - r^2) / n), so that an unluckily low estimate on a slow trajectory does not narrow its
    intervals: without the second term a median's interval at lag 0.95, n = 60 covered 0.91 (its ceiling,
    the data's whole range, 0.94). Then clipped at 0 (negative correlation never narrows an interval) and
    MAX_RHO.
    """
    x = np.asarray(series, dtype=np.float64).ravel()
    r = lag1(x)
    if x.size < 3 or np.unique(x).size < 2:  # a constant series has no correlation to correct
        return Trajectory(int(x.size), r, 0.0)
    allowance = (2.0 + 8.0 * r) / x.size + 0.5 * math.sqrt(max(1.0 - r * r, 0.0) / x.size)
    return Trajectory(int(x.size), r, min(max(r + allowance, 0.0), MAX_RHO))


# --- one method's statistic ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class Within:
    """The statistic "% of errors at most ``threshold``" over an axis (a failure, inf, is outside); higher is better."""

    threshold: float

    def __call__(self, x, axis=None):
        return 100.0 * np.mean(np.asarray(x) <= self.threshold, axis=axis)


def within(threshold: float) -> Within:
    """The "% within ``threshold``" statistic (percent, so that its differences are in percentage points)."""
    if not threshold > 0:
        raise ValueError(f"within: expected a positive threshold, got {threshold!r}")
    return Within(float(threshold))


def _seed_mean_stat(values: np.ndarray, statistic: Statistic) -> np.ndarray:
    """The statistic over images (axis 1) of each resample and seed, averaged over seeds: (R, n, k) -> (R,)."""
    return np.mean(statistic(values, axis=1), axis=1)  # (R, k) -> (R,); inf when any seed's is inf


def _resampled(arrays: list[np.ndarray], statistic: Statistic, n_resamples: int, seed: int) -> list[np.ndarray]:
    """The statistic of each array over the same bootstrap resamples of its rows (images): (R, n_seeds) each,
    one value per resample and seed.

    Each array is (n_images, n_seeds); one index set is drawn per resample and applied to every array and
    seed, which is what makes a two-method comparison paired.
    """
    n, width = arrays[0].shape[0], sum(a.shape[1] for a in arrays)
    rng = np.random.default_rng(seed)
    block = max(1, _BLOCK_VALUES // max(1, n * width))
    out: list[list[np.ndarray]] = [[] for _ in arrays]
    for start in range(0, n_resamples, block):
        idx = rng.integers(0, n, size=(min(block, n_resamples - start), n))  # (R_block, n)
        for acc, values in zip(out, arrays):
            acc.append(statistic(values[idx], axis=1))  # values[idx]: (R_block, n, k) -> (R_block, k)
    return [np.concatenate(acc) for acc in out]


def point_statistic(values, statistic: str | Statistic = "median") -> float:
    """The statistic over images, averaged over seeds when ``values`` is (n_images, n_seeds)."""
    x = _as_columns(values)
    return float(_seed_mean_stat(x[None], resolve_statistic(statistic))[0])


def sign_test_rank(n_eff: float, level: float) -> float:
    """The lower end's rank (1-based, real) among ``n_eff`` independent images of the sign test's interval of a
    median: one more than the largest k with P(Binomial(n_eff, 1/2) <= k) <= (1 - level) / 2, the binomial
    of a real size through the regularized incomplete beta; 0 where even k = 0 exceeds it (the interval is
    then the whole data). For a whole ``n_eff`` it is the textbook order statistic of the sign test."""
    from scipy import optimize, special

    tail = (1.0 - level) / 2.0
    below = lambda k: float(special.betainc(n_eff - k, k + 1.0, 0.5)) - tail  # noqa: E731  P(Bin <= k) - tail
    if n_eff <= 1.0 or below(0.0) > 0:
        return 0.0
    return 1.0 + float(optimize.brentq(below, 0.0, n_eff / 2.0, xtol=1e-9))


def median_interval(values, n_eff: float, level: float = 0.95) -> tuple[float, float]:
    """The sign test's interval of a median at ``n_eff`` effectively independent images: two order statistics of
    the data (:func:`sign_test_rank`, its rank scaled from ``n_eff`` to the data's ``n``), never beyond the
    smallest and largest error. (n_images, n_seeds): each seed's ends, averaged over seeds."""
    x = np.sort(_as_columns(values), axis=0)
    n = x.shape[0]
    lower = min(max(int(math.floor(sign_test_rank(n_eff, level) * n / n_eff + 1e-9)), 1), (n + 1) // 2)
    return float(np.mean(x[lower - 1])), float(np.mean(x[n - lower]))


def bootstrap_ci(
    values, statistic: str | Statistic, *, level: float = 0.95, lower_bound: float | None = 0.0,
    upper_bound: float | None = None,
) -> tuple[float, float]:
    """Interval of one method's median or mean over the test images (rows of ``values``, in capture order).

    The images count as ``n_eff`` (:func:`trajectory` of the per-image errors, averaged over seeds). A median
    gets the sign test's order statistics at ``n_eff`` (:func:`median_interval`); a mean the t interval with
    the standard error widened by the trajectory's factor and n_eff - 1 degrees of freedom (at least 1), cut
    to the smallest and largest per-image error: either way the interval lies inside the range the statistic
    can take on these data, and then inside [``lower_bound``, ``upper_bound``]. ``values``: (n_images,)
    errors, or (n_images, n_seeds) for several training runs (the statistic is the mean over seeds of the
    per-seed statistic; the seeds' own spread is the t interval of :func:`t_interval`). The name is the
    former one (the percentile bootstrap, which left the data's range once widened).
    """
    _check_level(level)
    x = _as_columns(values)
    stat = resolve_statistic(statistic)
    per_image = np.mean(x, axis=1)
    traj = trajectory(per_image)
    if stat is np.median:
        low, high = median_interval(x, traj.n_eff, level)
    elif stat is np.mean:
        est = float(np.mean(per_image))
        if not np.isfinite(est):
            return est, est
        sd = float(np.std(per_image))  # about the sample's mean: n_eff / (n_eff - 1) makes it the true spread
        se = sd * traj.factor * math.sqrt(traj.spread_correction / len(per_image))
        half = float(_scipy_stats().t.ppf(0.5 + level / 2.0, max(traj.n_eff - 1.0, 1.0))) * se
        low, high = max(est - half, float(np.min(per_image))), min(est + half, float(np.max(per_image)))
    else:
        raise ValueError("bootstrap_ci: expected the median or the mean")
    if lower_bound is not None:
        low = max(low, lower_bound)
    if upper_bound is not None:
        high = min(high, upper_bound)
    return float(low), float(high)


def proportion_ci(ok, level: float = 0.95, *, errors=None) -> tuple[float, float, float]:
    """(percent, low, high) of a "% within" figure: Clopper-Pearson on the effective number of images.

    ``ok``: (n_images,) or (n_images, n_seeds) booleans, rows in capture order; ``errors``: the errors (or a
    list of them, e.g. position and rotation for a pair of bounds) that ``ok`` thresholds. The share over all
    seeds and images; its interval the beta quantiles at ``n_eff = n / f**2`` images, ``f`` the trajectory's
    factor of the errors (the most correlated of them): a thresholded series is as correlated as the errors
    beneath it, and its own lag 1 under-counts that (a rare share of a slow series may show no image inside
    at all). Without ``errors``, the per-image share's own trajectory. 0 of 60 independent images gives
    [0, 5.96] %; the interval always holds the share.
    """
    _check_level(level)
    x = np.asarray(ok, dtype=np.float64)
    x = x[:, None] if x.ndim == 1 else x
    share = float(np.mean(x))
    if errors is None:
        n = trajectory(np.mean(x, axis=1)).n_eff
    else:
        series = errors if isinstance(errors, (list, tuple)) else [errors]
        n = min(trajectory(np.mean(_as_columns(e), axis=1)).n_eff for e in series)
    k = share * n
    beta = _scipy_stats().beta
    tail = (1.0 - level) / 2.0
    low = 0.0 if k <= 0 else float(beta.ppf(tail, k, n - k + 1))
    high = 1.0 if k >= n else float(beta.ppf(1.0 - tail, k + 1, n - k))
    return 100.0 * share, 100.0 * min(low, share), 100.0 * max(high, share)


def t_interval(values, level: float = 0.95) -> tuple[float, float, float]:
    """(mean, low, high): the Student t interval of the mean of ``values`` (e.g. one statistic per seed).

    One value gives (value, nan, nan); a non-finite value gives (mean, nan, nan): no spread to speak of.
    """
    _check_level(level)
    x = np.asarray(values, dtype=np.float64).ravel()
    if x.size == 0:
        raise ValueError("t_interval: no values")
    mean = float(np.mean(x))
    if x.size == 1 or not np.all(np.isfinite(x)):
        return mean, math.nan, math.nan
    half = float(_scipy_stats().t.ppf(0.5 + level / 2.0, x.size - 1) * np.std(x, ddof=1) / math.sqrt(x.size))
    return mean, mean - half, mean + half


# --- two methods on the same images -------------------------------------------------------------------------


def paired_complete(a, b) -> tuple[np.ndarray, np.ndarray, int]:
    """The rows (images) both methods scored in every seed, and how many were left out (a mean's pairs)."""
    a, b = _as_columns(a), _as_columns(b)
    keep = np.isfinite(a).all(axis=1) & np.isfinite(b).all(axis=1)
    return a[keep], b[keep], int(np.sum(~keep))


@dataclass(frozen=True)
class Comparison:
    """The difference of a statistic between two methods on the same images, with its uncertainty.

    ``difference`` = stat(a) - stat(b) (each the mean over its seeds; NaN where both are infinite in a
    seed: no difference is defined); ``se`` its standard error, the images' part (what the test images
    share across seeds: bootstrap, widened by the trajectory factor) and the seeds' part (variance over
    seeds / k, each run's own noise on the images included) combined; ``df`` the t distribution's degrees
    of freedom (:func:`degrees_of_freedom`).
    ``left_out``: images a mean comparison left out (a method failed them in some seed).
    """

    difference: float
    se: float
    df: float
    se_images: float
    se_seeds: float  # 0 where neither side has several seeds
    n: int  # images
    seeds: tuple[int, int]  # runs of a and of b
    trajectory: Trajectory
    left_out: int = 0
    se_runs: float = 0.0  # the part of se_seeds that is each run's own noise on these images (falls with more images too)
    bounds: tuple[float, float] = (-math.inf, math.inf)  # the least and the most the difference can be on these data

    def interval(self, level: float = 0.95) -> tuple[float, float]:
        """The t interval at ``level``, cut to :attr:`bounds`: a ratio to a chance whose median is itself
        uncertain would otherwise reach far past any ratio the errors allow (0.19 [0.001, 35.6] in one run)."""
        _check_level(level)
        if not np.isfinite(self.difference) or not np.isfinite(self.se):
            return -math.inf, math.inf
        half = self.quantile(0.5 + level / 2.0) * self.se
        low, high = self.bounds
        return max(self.difference - half, min(low, self.difference)), min(self.difference + half, max(high, self.difference))

    def quantile(self, q: float) -> float:
        return float(_scipy_stats().t.ppf(q, self.df)) if np.isfinite(self.df) else float(_scipy_stats().norm.ppf(q))

    def p_above(self, value: float) -> float:
        """One-sided p for "the true difference is above ``value``" (small when the estimate is well above);
        NaN where the difference is not a number (no test)."""
        if not np.isfinite(self.difference):
            return math.nan
        if self.se == 0 or not np.isfinite(self.se):
            return 0.0 if self.se == 0 and self.difference > value else 1.0
        z = (self.difference - value) / self.se
        dist = _scipy_stats().t(self.df) if np.isfinite(self.df) else _scipy_stats().norm
        return float(dist.sf(z))

    def p_below(self, value: float) -> float:
        """One-sided p for "the true difference is below ``value``"."""
        flipped = dataclasses.replace(self, difference=-self.difference)
        return flipped.p_above(-value)

    def p_two_sided(self) -> float:
        """p for "the true difference is not 0"; 1.0 where there is no difference at all, NaN where none is defined."""
        if math.isnan(self.difference):
            return math.nan
        if self.difference == 0:
            return 1.0
        return min(1.0, 2.0 * min(self.p_above(0.0), self.p_below(0.0)))

    def mde(self, alpha: float, power: float = 0.8) -> float:
        """The smallest |difference| a two-sided test at ``alpha`` detects with probability ``power`` here."""
        if not np.isfinite(self.se):
            return math.inf
        return (self.quantile(1.0 - alpha / 2.0) + self.quantile(power)) * self.se


def _robust_se(samples: np.ndarray) -> float:
    """The bootstrap distribution's spread as a standard error: its central 95 % half-width / 1.96.

    Not its standard deviation: a median's resamples jump now and then across a gap in the errors
    (a few failures, two clusters), and those rare jumps would dominate a variance.
    """
    with np.errstate(invalid="ignore"):  # inf - inf between failed resamples: NaN, read as no bound
        low, high = np.quantile(samples, [0.025, 0.975])
    width = float(high - low)
    return width / (2.0 * 1.959963984540054) if np.isfinite(width) else math.inf


def share_floor(n_eff: float) -> float:
    """The least standard error of a difference of two shares (percentage points) on ``n_eff`` images: that of
    one image discordant each way among n_eff + 2 (Agresti and Caffo's added pairs), 100 sqrt(2) / (n_eff + 2).
    Where no image falls inside either method's bound (a rare share along a slow trajectory) the bootstrap
    sees no spread at all, and the interval would be [0, 0]."""
    return 100.0 * math.sqrt(2.0) / (n_eff + 2.0)


def image_df(traj: Trajectory) -> float:
    """Degrees of freedom of the images' variance: those of a variance estimated from an AR(1) series,
    n (1 - rho^2) / (1 + rho^2) (Bartlett), at least 2. Not n_eff - 1, whose t quantile (12.7 at n_eff = 2)
    swamped a ratio to chance at lag 0.85; the estimated correlation's own error is what the df stands for."""
    r2 = traj.rho ** 2
    return max(traj.n * (1.0 - r2) / (1.0 + r2), 2.0)


SEEDS_BOUND = 0.05  # the seeds' variance enters the degrees of freedom at its one-sided 95 % upper bound


def degrees_of_freedom(v_images: float, df_images: float, v_seeds: float, df_seeds: float) -> float:
    """The t quantile's degrees of freedom for v_images + v_seeds: Welch-Satterthwaite's, with the seeds' variance
    taken at its one-sided 95 % upper bound, v_seeds df / chi2_0.05(df) (x 19.5 at k = 3, x 5.6 at k = 5); inf
    where neither part has a finite df.

    Satterthwaite's own, read off the estimated parts, rose just where a few seeds happened to agree and their
    part came out small, and so narrowed the interval most when it was already too narrow. A family of 24
    claims spends p < 0.05 / 24 = 0.0021 per null claim; on planted data at k = 3, n = 200, lag 0 (4000 claims,
    bench/calibration.py's model) Satterthwaite's own gave 0.75-1.03 %, at the seeds' bound 0.22-0.25 %, and the
    seeds' k - 1 alone 0.10-0.20 %, at the cost of a 24-claim family needing t > 22 at k = 3 however small the
    seeds' part. A difference whose images' part outweighs its seeds' many times keeps the images' degrees.
    """
    if not np.isfinite(v_images + v_seeds) or v_images + v_seeds == 0:
        return math.inf
    bound = v_seeds * df_seeds / float(_scipy_stats().chi2.ppf(SEEDS_BOUND, df_seeds)) if v_seeds > 0 else 0.0
    terms = (v_images ** 2 / df_images if v_images > 0 else 0.0) + (bound ** 2 / df_seeds if bound > 0 else 0.0)
    return (v_images + bound) ** 2 / terms if terms > 0 else math.inf


def _seed_variance(per_seed: np.ndarray) -> float:
    """Variance of the mean over seeds of a per-seed statistic (0 with one seed)."""
    if per_seed.size < 2:
        return 0.0
    if not np.all(np.isfinite(per_seed)):
        return math.inf
    return float(np.var(per_seed, ddof=1) / per_seed.size)


def _statistic_range(x: np.ndarray, stat: Statistic) -> tuple[float, float]:
    """The least and the most the seeds' mean of the statistic can be on errors ``x`` (n_images, n_seeds): a
    share in [0, 100], a median or a mean between each seed's smallest and largest error."""
    if isinstance(stat, Within):
        return 0.0, 100.0
    return float(np.mean(np.min(x, axis=0))), float(np.mean(np.max(x, axis=0)))


def _run_part(boot: np.ndarray) -> float:
    """The part of the bootstrap variance of a seed-averaged statistic that is each run's own noise on the
    images, from (R, k) per-seed resampled statistics: a seed's column varies as C + R (the images' common
    part, the run's own), the seeds' mean as C + R / k, so R / k = (mean of the columns' variances - the
    mean's variance) / (k - 1). 0 with one seed, or where a failure leaves no finite spread to split.

    The seeds' variance counts this noise already (runs of different seeds err on different images):
    left in the images' part too, it was counted twice, and its many degrees of freedom then narrowed the t
    quantile most where the few seeds happened to agree (a paired median difference at k = 3 covered 0.887
    of its nominal 0.90, n = 200, lag 0)."""
    k = boot.shape[1]
    if k < 2:
        return 0.0
    with np.errstate(invalid="ignore"):  # inf - inf between failed resamples: no spread to split
        columns = np.mean([_robust_se(boot[:, j]) ** 2 for j in range(k)])
        part = (columns - _robust_se(np.mean(boot, axis=1)) ** 2) / (k - 1)
    return float(part) if np.isfinite(part) and part > 0 else 0.0


def compare(
    errors_a, errors_b, statistic: str | Statistic = "median", *, n_resamples: int = RESAMPLES, seed: int = 0,
    paired_seeds: bool = True, transform: Callable[[np.ndarray], np.ndarray] | None = None,
) -> Comparison:
    """Compare two methods on the same test images (row i of both is the same image, in capture order).

    ``errors_a``, ``errors_b``: (n_images,) or (n_images, n_seeds). The estimand is
    T(stat(a)) - T(stat(b)), each stat the mean over seeds of the per-seed statistic, T ``transform``
    (identity, or e.g. ``np.log`` for a ratio). A mean is over the images both methods scored in every
    seed (:func:`paired_complete`; ``left_out`` counts the rest).

    Its seeds' part: with the same k >= 2 seeds on both sides and ``paired_seeds`` (seed i of a with seed
    i of b), the variance of the per-seed differences / k, else each side's variance over its seeds / k,
    summed (0 for a side with one run); either way it holds each run's own noise on these images too. Its
    images' part, the variance the test images share across seeds (what another test split would change):
    the bootstrap variance of the difference (images resampled jointly for both methods and all seeds;
    :func:`_robust_se`) less the runs' own noise the seeds' part already holds (:func:`_run_part`), times
    the trajectory's widening of the per-image differences of ranks (each method's errors ranked, seeds
    averaged: the per-image part of a median's or a share's difference, and robust for a mean's), with
    :func:`image_df` degrees of freedom. :func:`degrees_of_freedom` combines the two.
    """
    a, b = _as_columns(errors_a), _as_columns(errors_b)
    if a.shape[0] != b.shape[0]:
        raise ValueError(f"compare: {a.shape[0]} images for a but {b.shape[0]} for b")
    stat = resolve_statistic(statistic)
    left_out = 0
    if stat is np.mean:
        a, b, left_out = paired_complete(a, b)
        if a.shape[0] == 0:
            raise ValueError("compare: no image that both methods scored, so no mean to compare")
    tr = (lambda v: v) if transform is None else transform

    def t(x):
        with np.errstate(divide="ignore", invalid="ignore"):
            return tr(np.asarray(x, dtype=np.float64))

    per_a = np.array([point_statistic(a[:, k], stat) for k in range(a.shape[1])])
    per_b = np.array([point_statistic(b[:, k], stat) for k in range(b.shape[1])])
    with np.errstate(invalid="ignore"):  # inf - inf: a seed in which both failed defines no difference
        d = float(t(np.mean(per_a)) - t(np.mean(per_b)))
    sa, sb = _resampled([a, b], stat, n_resamples, seed)  # (R, k_a), (R, k_b)
    paired = paired_seeds and a.shape[1] == b.shape[1] >= 2
    with np.errstate(invalid="ignore"):
        boot = difference(t(np.mean(sa, axis=1)), t(np.mean(sb, axis=1)))  # both the same infinity: no evidence
        runs = _run_part(difference(t(sa), t(sb))) if paired else _run_part(t(sa)) + _run_part(t(sb))
    if stat is np.mean:  # a mean's per-image part is the difference itself
        per_image = np.mean(a, axis=1) - np.mean(b, axis=1)
    else:  # a median's or a share's follows each method's rank (its empirical distribution function) at the image
        per_image = np.mean(np.apply_along_axis(ranks, 0, a), axis=1) - np.mean(np.apply_along_axis(ranks, 0, b), axis=1)
    traj = trajectory(per_image)
    v_images = max(_robust_se(boot) ** 2 - runs, 0.0) * traj.factor ** 2 * traj.spread_correction
    if isinstance(stat, Within):  # never collapsing where no image is inside (or outside) for either method
        v_images = max(v_images, share_floor(traj.n_eff) ** 2)
    with np.errstate(invalid="ignore"):
        if paired:
            v_seeds, df_seeds = _seed_variance(t(per_a) - t(per_b)), a.shape[1] - 1
        else:
            v_seeds = _seed_variance(t(per_a)) + _seed_variance(t(per_b))
            several = [k for k in (a.shape[1], b.shape[1]) if k >= 2]
            df_seeds = min(several) - 1 if several else 1
    df = degrees_of_freedom(v_images, image_df(traj), v_seeds, df_seeds)
    se = math.sqrt(v_images + v_seeds) if np.isfinite(v_images + v_seeds) else math.inf
    root = lambda v: math.sqrt(v) if np.isfinite(v) else math.inf  # noqa: E731
    (low_a, high_a), (low_b, high_b) = _statistic_range(a, stat), _statistic_range(b, stat)
    with np.errstate(invalid="ignore"):
        bounds = (float(t(low_a) - t(high_b)), float(t(high_a) - t(low_b)))
    return Comparison(d, se, df, root(v_images), root(v_seeds), int(a.shape[0]), (a.shape[1], b.shape[1]), traj,
                      left_out, root(min(runs * traj.factor ** 2 * traj.spread_correction, v_seeds)),
                      tuple(end if np.isfinite(end) else sign * math.inf for end, sign in zip(bounds, (-1, 1))))


# --- a family of claims -------------------------------------------------------------------------------------


def holm(p_values) -> list[float]:
    """Holm's step-down adjusted p-values of a family (NaN entries are left out of it and stay NaN).

    Holm rather than Benjamini-Hochberg: a reviewer signs each verdict, so the family-wise error (any
    false verdict at all) is the rate to hold, and Holm holds it at alpha under any dependence between
    claims (they share methods and images), uniformly more powerful than Bonferroni.
    """
    p = np.asarray(p_values, dtype=np.float64)
    out = np.full(p.shape, np.nan)
    idx = np.flatnonzero(np.isfinite(p))
    m = idx.size
    running = 0.0
    for rank, i in enumerate(idx[np.argsort(p[idx], kind="stable")]):
        running = max(running, min(1.0, (m - rank) * p[i]))
        out[i] = running
    return out.tolist()


KINDS = ("better", "tie", "no_worse")
VERDICTS = ("supported", "reversed", "not supported", "inconclusive")


@dataclass(frozen=True)
class Test:
    """The claim's own test (``p``) and the secondary one that can contradict it (``p_secondary``)."""

    p: float
    p_secondary: float
    secondary: str  # the verdict the secondary test gives when it passes


def claim_test(c: Comparison, kind: str, margin: float, expected_sign: int = -1) -> Test:
    """The p-values of a claim about ``c`` (d = stat(a) - stat(b)) with an equivalence ``margin`` (units of d).

    ``expected_sign`` -1 when a lower statistic is better (errors), +1 when higher is better.
    ``kind``: ``better`` (a better than b: two-sided test of d = 0; secondary: a tie inside +-margin,
    TOST), ``tie`` (|d| < margin, TOST; secondary: |d| > margin, a real difference), ``no_worse``
    (a not worse than b by more than margin, one-sided; secondary: worse by more than margin).
    """
    if kind not in KINDS:
        raise ValueError(f"kind: expected one of {KINDS}, got {kind!r}")
    if expected_sign not in (-1, 1):
        raise ValueError(f"expected_sign: expected -1 or +1, got {expected_sign!r}")
    if not margin >= 0:
        raise ValueError(f"margin: expected a non-negative number, got {margin!r}")
    tost = max(c.p_above(-margin), c.p_below(margin))
    beyond = min(1.0, 2.0 * min(c.p_above(margin), c.p_below(-margin)))
    if kind == "better":
        return Test(c.p_two_sided(), tost, "not supported")
    if kind == "tie":
        return Test(tost, beyond, "not supported")
    # no_worse: a's statistic not worse than b's by more than the margin (worse: above for errors)
    if expected_sign < 0:
        return Test(c.p_below(margin), c.p_above(margin), "reversed")
    return Test(c.p_above(-margin), c.p_below(-margin), "reversed")


def verdict(c: Comparison, kind: str, test: Test, p_adjusted: float, family: int, alpha: float,
            expected_sign: int = -1) -> str:
    """One of :data:`VERDICTS` for a claim, from its Holm-adjusted p (module docstring)."""
    if math.isnan(p_adjusted):
        return "inconclusive"
    if p_adjusted < alpha:
        if kind == "better":
            return "supported" if c.difference * expected_sign > 0 else "reversed"
        return "supported"
    if test.p_secondary * max(family, 1) < alpha:
        return test.secondary
    return "inconclusive"
