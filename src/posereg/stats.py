"""Uncertainty for the report: bootstrap intervals over test images, t-intervals over seeds, paired tests, verdicts.

The seeds compare variants by one number each from one training run; these functions say how sure a
comparison on our own runs is. Two sources of variation are covered separately:

- **Test images** (one run of each method, or a method's seeds averaged): a percentile bootstrap that
  resamples image indices with a fixed seed (``numpy.random.default_rng(seed)``), jointly for the two
  methods of a comparison, and a two-sided Wilcoxon signed-rank test on the per-image differences.
- **Training seeds** (both methods trained with the same number >= 2 of seeds): a Student t interval of
  the mean per-seed difference and a paired t-test (``scipy.stats.ttest_rel``). Not the Wilcoxon: with
  n seeds its smallest two-sided p is 2 / 2**n, so with fewer than 6 seeds it can never reach p < 0.05.

Failed images. An image that a method failed on has an infinite error (NaN is read as a failure too):
a median over errors with failures is finite while fewer than half failed and inf otherwise, a mean is
inf as soon as one failed, and a "% within threshold" figure (:func:`within`) counts a failure as
outside. Where both statistics are inf, their difference is 0 (equally failed), not NaN. Interval ends
are order statistics of the bootstrap distribution (the ``lower`` quantile for the low end, ``higher``
for the high end): they never interpolate between inf and a number, and are a little conservative.

Verdict (:func:`verdict`), for a claim "A is better than B" judged on the difference d = stat(A) - stat(B)
with interval [low, high] and p-value p, with ``expected_sign`` -1 when lower is better (errors) and +1
when higher is better ("% within"):

- **supported**: the interval excludes 0 on the expected side (high < 0 for -1, low > 0 for +1) and p < alpha;
- **reversed**: the interval excludes 0 on the opposite side and p < alpha;
- **not supported**: the interval contains 0 and lies inside the equivalence margin, -margin <= low and
  high <= margin (so any effect is smaller than the margin); only given a margin;
- **inconclusive**: anything else (a wide interval around 0, interval and test disagreeing, a NaN).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np


def _scipy_stats():
    # Imported where a test or a t quantile is needed: scipy.stats takes 1.3-1.7 s to import, which every
    # evaluate stage (bootstrap intervals only) would otherwise pay.
    from scipy import stats

    return stats


# A statistic reduces one axis of an error array, like ``np.median(x, axis=1)``: ``statistic(x, axis=k)``.
Statistic = Callable[..., np.ndarray]

STATISTICS: dict[str, Statistic] = {"median": np.median, "mean": np.mean}

# Resamples are drawn in blocks so that (block, images, seeds) stays near this many values in memory.
_BLOCK_VALUES = 4_000_000


@dataclass(frozen=True)
class Paired:
    """A paired comparison: the difference a - b of a statistic, its interval and a test's p-value."""

    difference: float
    low: float
    high: float
    p_value: float
    n: int  # images or seeds paired
    test: str


def as_errors(values) -> np.ndarray:
    """Errors as float64 with every non-finite value (a failed image: inf or NaN) set to +inf."""
    x = np.array(values, dtype=np.float64)
    x[~np.isfinite(x)] = np.inf
    return x


def within(threshold: float) -> Statistic:
    """The "% within threshold" statistic: percent of errors <= threshold; a failure (inf) is outside."""

    def percent_within(x, axis=None):
        return 100.0 * np.mean(np.asarray(x) <= threshold, axis=axis)

    return percent_within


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


def _interval(samples: np.ndarray, level: float) -> tuple[float, float]:
    """Percentile interval from order statistics (never interpolates, so inf ends stay inf, never NaN)."""
    tail = (1.0 - level) / 2.0
    low = np.quantile(samples, tail, method="lower")
    high = np.quantile(samples, 1.0 - tail, method="higher")
    return float(low), float(high)


def _check_level(level: float) -> None:
    if not 0.0 < level < 1.0:
        raise ValueError(f"level: expected a number in (0, 1), got {level!r}")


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


def _as_columns(values) -> np.ndarray:
    """(n_images,) or (n_images, n_seeds) errors as a (n_images, n_seeds) array of errors."""
    x = as_errors(values)
    if x.ndim == 1:
        x = x[:, None]
    if x.ndim != 2 or x.shape[0] == 0 or x.shape[1] == 0:
        raise ValueError(f"expected errors of shape (n_images,) or (n_images, n_seeds), got shape {x.shape}")
    return x


def point_statistic(values, statistic: str | Statistic = "median") -> float:
    """The statistic over images, averaged over seeds when ``values`` is (n_images, n_seeds)."""
    x = _as_columns(values)
    return float(_seed_mean_stat(x[None], resolve_statistic(statistic))[0])


def bootstrap_ci(
    values, statistic: str | Statistic, *, n_resamples: int = 2000, level: float = 0.95, seed: int = 0,
) -> tuple[float, float]:
    """Percentile bootstrap interval of ``statistic`` over test images (the rows of ``values``).

    ``values``: (n_images,) errors, or (n_images, n_seeds) when a method has several runs (the statistic
    is then the mean over seeds of the per-seed statistic; images are resampled jointly for all seeds).
    ``statistic``: "median", "mean", or a callable reducing an axis like numpy does, ``statistic(x, axis=k)``
    (e.g. ``np.median``, :func:`within`); it is called on (resamples, images, seeds) arrays with axis=1.
    """
    _check_level(level)
    x = _as_columns(values)
    (samples,) = _resampled([x], resolve_statistic(statistic), n_resamples, seed)
    return _interval(samples, level)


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


def _ranked_differences(d: np.ndarray) -> np.ndarray:
    """Per-image differences with +-inf (one method failed the image) set to +-(2 * largest finite |d| + 1).

    The replacement ranks above every finite difference, and several such images tie at the top rank,
    which is all the signed-rank test uses; the value itself is never reported.
    """
    finite = d[np.isfinite(d)]
    big = 2.0 * (float(np.max(np.abs(finite))) if finite.size else 0.0) + 1.0
    return np.where(np.isposinf(d), big, np.where(np.isneginf(d), -big, d))


def wilcoxon_p(d) -> float:
    """Two-sided Wilcoxon signed-rank p-value of per-image differences; 1.0 when every difference is 0.

    Zero differences are dropped first (Wilcoxon's own treatment, scipy's default ``zero_method``), so that
    scipy can use its exact distribution for small samples, which it does not once zeros are present.
    """
    d = _ranked_differences(np.asarray(d, dtype=np.float64))
    d = d[d != 0]
    if d.size == 0:
        return 1.0
    return float(_scipy_stats().wilcoxon(d, alternative="two-sided").pvalue)


def paired_difference(
    errors_a, errors_b, *, metric: str | Statistic = "median", n_resamples: int = 2000, seed: int = 0,
    level: float = 0.95,
) -> Paired:
    """Compare two methods on the same test images (row i of both is the same image).

    ``difference`` is stat(a) - stat(b) (see :func:`bootstrap_ci` for ``metric`` and for (n_images, n_seeds)
    input); [low, high] is a paired percentile bootstrap interval (image indices resampled jointly);
    ``p_value`` is the two-sided Wilcoxon signed-rank test of the per-image differences a_i - b_i, an
    image's error being its mean over seeds. Both failed: difference 0 (dropped by the test, like any
    tie); one failed: ranked as larger than every finite difference (:func:`_ranked_differences`).
    The test is about per-image differences, the interval about the statistic: both must agree for a
    verdict other than "inconclusive".
    """
    _check_level(level)
    a, b = _as_columns(errors_a), _as_columns(errors_b)
    if a.shape[0] != b.shape[0]:
        raise ValueError(f"paired_difference: {a.shape[0]} images for a but {b.shape[0]} for b")
    statistic = resolve_statistic(metric)
    diff = float(difference(point_statistic(a, statistic), point_statistic(b, statistic)))
    sa, sb = _resampled([a, b], statistic, n_resamples, seed)
    low, high = _interval(difference(sa, sb), level)
    p = wilcoxon_p(difference(np.mean(a, axis=1), np.mean(b, axis=1)))
    return Paired(diff, low, high, p, int(a.shape[0]), "wilcoxon over images")


def paired_over_seeds(stat_a_per_seed, stat_b_per_seed, level: float = 0.95) -> Paired:
    """Compare per-seed statistics of two methods trained with the same seeds (element i: seed i of both).

    ``difference`` is the mean of a_i - b_i with its t interval (:func:`t_interval`); ``p_value`` is the
    paired t-test (``ttest_rel``), since a Wilcoxon over fewer than 6 seeds cannot reach p < 0.05. With
    identical differences the test is degenerate: p = 1 if they are all 0, else 0. A non-finite per-seed
    statistic, or a single seed, gives NaN interval and p (an "inconclusive" verdict).
    """
    a = np.asarray(stat_a_per_seed, dtype=np.float64).ravel()
    b = np.asarray(stat_b_per_seed, dtype=np.float64).ravel()
    if a.size != b.size or a.size == 0:
        raise ValueError(f"paired_over_seeds: {a.size} seeds for a but {b.size} for b")
    d = difference(a, b)
    mean, low, high = t_interval(d, level)
    if a.size < 2 or not np.all(np.isfinite(d)):
        p = math.nan
    elif np.all(d == d[0]):
        p = 1.0 if d[0] == 0 else 0.0
    else:
        p = float(_scipy_stats().ttest_rel(a, b).pvalue)
    return Paired(mean, low, high, p, int(a.size), "paired t over seeds")


VERDICTS = ("supported", "reversed", "not supported", "inconclusive")


def verdict(
    diff_low: float, diff_high: float, p: float, expected_sign: int, alpha: float = 0.05,
    margin: float | None = None,
) -> str:
    """One of :data:`VERDICTS` for a claim "A is better than B", as defined in the module docstring.

    ``expected_sign``: -1 when the claim expects stat(A) - stat(B) < 0 (errors), +1 when > 0 ("% within").
    ``margin``: the equivalence margin, in the statistic's units; without one, "not supported" is never given.
    """
    if expected_sign not in (-1, 1):
        raise ValueError(f"expected_sign: expected -1 or +1, got {expected_sign!r}")
    if margin is not None and not margin > 0:
        raise ValueError(f"margin: expected a positive number or None, got {margin!r}")
    if any(math.isnan(v) for v in (diff_low, diff_high, p)):
        return "inconclusive"
    below, above = diff_high < 0, diff_low > 0
    expected, opposite = (below, above) if expected_sign < 0 else (above, below)
    if expected and p < alpha:
        return "supported"
    if opposite and p < alpha:
        return "reversed"
    if margin is not None and diff_low <= 0 <= diff_high and -margin <= diff_low and diff_high <= margin:
        return "not supported"
    return "inconclusive"
