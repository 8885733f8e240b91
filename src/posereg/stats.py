"""Uncertainty for the report: intervals that count the trajectory and the training seeds, tests, verdicts.

Two sources of variation make a number on our test split uncertain, and every interval counts both:

- **Test images.** They come from one trajectory: neighbouring test frames look alike and their errors
  are correlated (lag-1 autocorrelation 0.5-0.8 on our captures). An i.i.d. bootstrap over such images
  covers 62-80 % instead of 95 %. Each interval here is the bootstrap over images (indices resampled
  jointly for every method and seed of a comparison, resampling seed fixed) with its spread widened by
  the AR(1) variance factor ``f = sqrt((1 + rho) / (1 - rho))``, ``rho`` the lag-1 autocorrelation of
  the ranks of the errors in capture order (:func:`trajectory`): ``n / f**2`` is the number of
  effectively independent images. Measured on simulated AR(1) errors (n = 60, lag 1 = 0.7,
  ``tests/test_stats.py``), this covers >= 0.90 where the i.i.d. bootstrap covers about 0.65 and a
  moving-block bootstrap of 10 frames about 0.80 (too few blocks in 60 frames to see the correlation).
- **Training seeds.** With k >= 2 training seeds, the spread of the per-seed statistic over seeds
  (on the same images) adds its variance / k (:func:`compare`): an equivalent of a two-level (seeds,
  then images) model, with Satterthwaite's degrees of freedom for the t quantile, so that 3 seeds
  give a fittingly wide interval. With one seed, training variation is unmeasured: a comparison
  involving a trained method is then descriptive only (:mod:`posereg.claims`).

A comparison's estimand is the difference of the two methods' statistics (median, mean, or "% within"),
each the mean over seeds of the per-seed statistic; its interval and its p-values are from one normal
(t) approximation with the standard error above, so they cannot disagree: the 95 % interval excludes 0
exactly when the two-sided p is under 0.05. "% within" figures of one method get a Clopper-Pearson
interval on the effective number of images (never collapsing at 0 % or 100 %).

Failed images. A failure (inf or NaN error) is the worst error: a median over errors with failures is
finite while fewer than half failed; "% within" counts it outside. A mean has no value with a failure
in it: a mean comparison is over the images both methods scored (:func:`paired_complete`), and the
report says how many were left out. Where both statistics of a resample are the same infinity, the
resample's difference is 0 (no evidence either way).

Claims (:func:`verdict`) are judged on the Holm-adjusted p (:func:`holm`) over the family of claims of
one run; a secondary conclusion (a tie where a difference was claimed, a contradiction of a tie or a
non-inferiority claim) only at Bonferroni's level alpha / m, the strictest of Holm's.
"""

from __future__ import annotations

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


def trajectory(series) -> Trajectory:
    """:class:`Trajectory` of ``series``: its rank lag-1 autocorrelation, bias-corrected for the interval.

    The lag-1 estimate of an AR(1) series is biased low by about (1 + 3 rho) / n (Kendall 1954); the
    correction is added before clipping at 0 (negative correlation never narrows an interval) and MAX_RHO.
    """
    x = np.asarray(series, dtype=np.float64).ravel()
    r = lag1(x)
    varies = x.size >= 3 and np.unique(x).size > 1  # a constant series has no correlation to correct
    rho = min(max(r + (1.0 + 3.0 * r) / x.size, 0.0), MAX_RHO) if varies else 0.0
    return Trajectory(int(x.size), r, rho)


# --- one method's statistic ---------------------------------------------------------------------------------


def _seed_mean_stat(values: np.ndarray, statistic: Statistic) -> np.ndarray:
    """The statistic over images (axis 1) of each resample and seed, averaged over seeds: (R, n, k) -> (R,)."""
    return np.mean(statistic(values, axis=1), axis=1)  # (R, k) -> (R,); inf when any seed's is inf


def _resampled(arrays: list[np.ndarray], statistic: Statistic, n_resamples: int, seed: int) -> list[np.ndarray]:
    """The statistic of each array over the same bootstrap resamples of its rows (images), one value per resample.

    Each array is (n_images, n_seeds); one index set is drawn per resample and applied to every array,
    which is what makes a two-method comparison paired.
    """
    n, width = arrays[0].shape[0], sum(a.shape[1] for a in arrays)
    rng = np.random.default_rng(seed)
    block = max(1, _BLOCK_VALUES // max(1, n * width))
    out: list[list[np.ndarray]] = [[] for _ in arrays]
    for start in range(0, n_resamples, block):
        idx = rng.integers(0, n, size=(min(block, n_resamples - start), n))  # (R_block, n)
        for acc, values in zip(out, arrays):
            acc.append(_seed_mean_stat(values[idx], statistic))  # values[idx]: (R_block, n, k)
    return [np.concatenate(acc) for acc in out]


def point_statistic(values, statistic: str | Statistic = "median") -> float:
    """The statistic over images, averaged over seeds when ``values`` is (n_images, n_seeds)."""
    x = _as_columns(values)
    return float(_seed_mean_stat(x[None], resolve_statistic(statistic))[0])


def _percentile_interval(samples: np.ndarray, level: float) -> tuple[float, float]:
    """Order statistics of the bootstrap distribution (never interpolating between inf and a number)."""
    tail = (1.0 - level) / 2.0
    return float(np.quantile(samples, tail, method="lower")), float(np.quantile(samples, 1.0 - tail, method="higher"))


def bootstrap_ci(
    values, statistic: str | Statistic, *, n_resamples: int = RESAMPLES, level: float = 0.95, seed: int = 0,
    lower_bound: float | None = 0.0, upper_bound: float | None = None,
) -> tuple[float, float]:
    """Interval of one method's ``statistic`` over the test images (rows of ``values``, in capture order).

    The percentile bootstrap interval, each end moved away from the estimate by the trajectory's factor
    (:func:`trajectory` of the per-image errors, averaged over seeds), then clipped to [``lower_bound``,
    ``upper_bound``] (errors are never negative, a rotation error never above 180 degrees). ``values``:
    (n_images,) errors, or (n_images, n_seeds) for several training runs (the statistic is the mean over
    seeds of the per-seed statistic; images resampled jointly for all seeds; the seeds' own spread is the
    t interval of :func:`t_interval`).
    """
    _check_level(level)
    x = _as_columns(values)
    stat = resolve_statistic(statistic)
    (samples,) = _resampled([x], stat, n_resamples, seed)
    low, high = _percentile_interval(samples, level)
    est = point_statistic(x, stat)
    if np.isfinite(est):
        f = trajectory(np.mean(x, axis=1)).factor
        low, high = est - f * (est - low), est + f * (high - est)
    if lower_bound is not None:
        low = max(low, lower_bound)
    if upper_bound is not None:
        high = min(high, upper_bound)
    return float(low), float(high)


def proportion_ci(ok, level: float = 0.95) -> tuple[float, float, float]:
    """(percent, low, high) of a "% within" figure: Clopper-Pearson on the effective number of images.

    ``ok``: (n_images,) or (n_images, n_seeds) booleans, rows in capture order. The share over all
    seeds and images, its interval from the beta quantiles with ``n_eff = n / f**2`` images
    (:func:`trajectory` of the per-image share); 0 of 60 independent images gives [0, 5.96] %.
    """
    _check_level(level)
    x = np.asarray(ok, dtype=np.float64)
    x = x[:, None] if x.ndim == 1 else x
    share = float(np.mean(x))
    n = trajectory(np.mean(x, axis=1)).n_eff
    k = share * n
    beta = _scipy_stats().beta
    tail = (1.0 - level) / 2.0
    low = 0.0 if k <= 0 else float(beta.ppf(tail, k, n - k + 1))
    high = 1.0 if k >= n else float(beta.ppf(1.0 - tail, k + 1, n - k))
    return 100.0 * share, 100.0 * low, 100.0 * high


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

    ``difference`` = stat(a) - stat(b) (each the mean over its seeds); ``se`` its standard error, the
    images' part (bootstrap, widened by the trajectory factor) and the seeds' part (variance over seeds
    / k) combined; ``df`` the t distribution's degrees of freedom (Satterthwaite, the images' part counted
    as normal: with n_eff - 1 degrees of freedom a strongly correlated capture, n_eff near 2, would get
    t's 12.7 for 1.96; inf with one seed).
    """

    difference: float
    se: float
    df: float
    se_images: float
    se_seeds: float  # 0 where neither side has several seeds
    n: int  # images
    seeds: tuple[int, int]  # runs of a and of b
    trajectory: Trajectory

    def interval(self, level: float = 0.95) -> tuple[float, float]:
        _check_level(level)
        if not np.isfinite(self.difference) or not np.isfinite(self.se):
            return -math.inf, math.inf
        half = self.quantile(0.5 + level / 2.0) * self.se
        return self.difference - half, self.difference + half

    def quantile(self, q: float) -> float:
        return float(_scipy_stats().t.ppf(q, self.df)) if np.isfinite(self.df) else float(_scipy_stats().norm.ppf(q))

    def p_above(self, value: float) -> float:
        """One-sided p for "the true difference is above ``value``" (small when the estimate is well above)."""
        if not np.isfinite(self.difference):
            return 1.0
        if self.se == 0 or not np.isfinite(self.se):
            return 0.0 if self.se == 0 and self.difference > value else 1.0
        z = (self.difference - value) / self.se
        dist = _scipy_stats().t(self.df) if np.isfinite(self.df) else _scipy_stats().norm
        return float(dist.sf(z))

    def p_below(self, value: float) -> float:
        """One-sided p for "the true difference is below ``value``"."""
        flipped = Comparison(-self.difference, self.se, self.df, self.se_images, self.se_seeds, self.n, self.seeds,
                             self.trajectory)
        return flipped.p_above(-value)

    def p_two_sided(self) -> float:
        """p for "the true difference is not 0"; 1.0 where there is no difference at all."""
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


def _satterthwaite(v_images: float, v_seeds: float, df_seeds: float) -> float:
    """Degrees of freedom of v_images + v_seeds, the images' part counted as normal (infinite df)."""
    if not v_seeds > 0 or not np.isfinite(v_images + v_seeds):
        return math.inf
    return (v_images + v_seeds) ** 2 / (v_seeds ** 2 / df_seeds)


def _seed_variance(per_seed: np.ndarray) -> float:
    """Variance of the mean over seeds of a per-seed statistic (0 with one seed)."""
    if per_seed.size < 2:
        return 0.0
    if not np.all(np.isfinite(per_seed)):
        return math.inf
    return float(np.var(per_seed, ddof=1) / per_seed.size)


def compare(
    errors_a, errors_b, statistic: str | Statistic = "median", *, n_resamples: int = RESAMPLES, seed: int = 0,
    paired_seeds: bool = True, transform: Callable[[np.ndarray], np.ndarray] | None = None,
) -> Comparison:
    """Compare two methods on the same test images (row i of both is the same image, in capture order).

    ``errors_a``, ``errors_b``: (n_images,) or (n_images, n_seeds). The estimand is
    T(stat(a)) - T(stat(b)), each stat the mean over seeds of the per-seed statistic, T ``transform``
    (identity, or e.g. ``np.log`` for a ratio). Its image part: the bootstrap spread of the
    difference (images resampled jointly for both methods and all seeds; :func:`_robust_se`) times the
    squared trajectory factor of the per-image differences of ranks; its seed part: with the same
    k >= 2 seeds on both sides and ``paired_seeds`` (seed i of a with seed i of b), the variance of the
    per-seed differences / k, else each side's variance over its seeds / k, summed (0 for a side with
    one run).
    """
    a, b = _as_columns(errors_a), _as_columns(errors_b)
    if a.shape[0] != b.shape[0]:
        raise ValueError(f"compare: {a.shape[0]} images for a but {b.shape[0]} for b")
    stat = resolve_statistic(statistic)
    tr = (lambda v: v) if transform is None else transform

    def diff(x, y):
        with np.errstate(divide="ignore", invalid="ignore"):
            return difference(tr(np.asarray(x, dtype=np.float64)), tr(np.asarray(y, dtype=np.float64)))

    per_a = np.array([point_statistic(a[:, k], stat) for k in range(a.shape[1])])
    per_b = np.array([point_statistic(b[:, k], stat) for k in range(b.shape[1])])
    d = float(diff(np.mean(per_a), np.mean(per_b)))
    sa, sb = _resampled([a, b], stat, n_resamples, seed)
    boot = diff(sa, sb)
    traj = trajectory(ranks(np.mean(a, axis=1)) - ranks(np.mean(b, axis=1)))
    v_images = (_robust_se(boot) * traj.factor) ** 2
    if paired_seeds and a.shape[1] == b.shape[1] >= 2:
        v_seeds, df_seeds = _seed_variance(diff(per_a, per_b)), a.shape[1] - 1
    else:
        v_seeds = _seed_variance(tr(per_a)) + _seed_variance(tr(per_b))
        several = [k for k in (a.shape[1], b.shape[1]) if k >= 2]
        df_seeds = min(several) - 1 if several else 1
    df = _satterthwaite(v_images, v_seeds, df_seeds)
    se = math.sqrt(v_images + v_seeds) if np.isfinite(v_images + v_seeds) else math.inf
    return Comparison(d, se, df, math.sqrt(v_images) if np.isfinite(v_images) else math.inf, math.sqrt(v_seeds)
                      if np.isfinite(v_seeds) else math.inf, int(a.shape[0]), (a.shape[1], b.shape[1]), traj)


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


def verdict(c: Comparison, kind: str, test: Test, p_adjusted: float, family: int, alpha: float = 0.05,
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
