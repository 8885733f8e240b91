"""Coverage of every interval the report prints, on planted errors along a correlated trajectory (issue 37).

Each planted test split has n images in capture order; a method's log error on image t in training seed s is

    mu + u_s + SIGMA * (sqrt(SHARED) * z_t + sqrt(1 - SHARED) * w_(s, t)),

z the images' own difficulty (shared by every method and seed), w a run's own noise, both stationary
Gaussian AR(1) series of lag-1 ``lag``, and u_s ~ N(0, TAU^2) the seed's effect. The true value of each
statistic is known in closed form: per seed the median is exp(mu + u_s), the mean exp(mu + u_s + SIGMA^2 / 2),
the share within exp(L) is Phi((L - mu - u_s) / SIGMA). A single method's interval (over the test images)
is scored against the mean over its seeds of the per-seed truth; a comparison's interval, which counts the
seeds too, against the difference over the seeds' population (with one seed: given that seed).

    python bench/calibration.py                 # the full grid: lag 0 .. 0.95, n 60 / 200, k 1 / 3 / 5
    python bench/calibration.py --reps 400 --families 2000

tests/test_calibration.py runs the same functions on fewer replicates.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np
from scipy import signal
from scipy import stats as sps

from posereg import stats

SIGMA, SHARED, TAU = 0.5, 0.6, 0.1  # log-error spread, the images' shared share of it, the seeds' spread
LAGS, SIZES, SEEDS = (0.0, 0.5, 0.7, 0.9, 0.95), (60, 200), (1, 3, 5)
RESAMPLES = 400  # the comparisons' bootstrap resamples here (the report's 2000 only steady the same estimate)


def ar1(rng, shape: tuple[int, ...], lag: float) -> np.ndarray:
    """Stationary unit-variance Gaussian AR(1) series along the last axis."""
    e = rng.normal(size=shape)
    e[..., 1:] *= math.sqrt(1.0 - lag ** 2)
    return signal.lfilter([1.0], [1.0, -lag], e, axis=-1)


def log_errors(rng, z: np.ndarray, k: int, lag: float, mu: float, tau: float = TAU) -> tuple[np.ndarray, np.ndarray]:
    """(n, k) log errors of one method on images of difficulty ``z`` and its (k,) seed effects."""
    u = rng.normal(0.0, tau, size=k) if k > 1 or tau else np.zeros(k)
    w = ar1(rng, (k, len(z)), lag).T
    return mu + u + SIGMA * (math.sqrt(SHARED) * z[:, None] + math.sqrt(1.0 - SHARED) * w), u


def _median_truth(mu, u):
    return float(np.mean(np.exp(mu + u)))


def _mean_truth(mu, u):
    return float(np.mean(np.exp(mu + u + SIGMA ** 2 / 2)))


def _share_truth(level, mu, u):
    return float(np.mean(sps.norm.cdf((level - mu - u) / SIGMA))) * 100.0


def _population(k: int, u_a, u_b, per_seed, population):
    """The comparison's truth: the seeds' population's with k >= 2 seeds, the drawn seed's with one."""
    return per_seed(u_a, u_b) if k == 1 else population


# --- one method's intervals ----------------------------------------------------------------------------------


def single(kind: str, rng, n: int, k: int, lag: float, share: float = 0.5) -> tuple[bool, bool, bool]:
    """(covered, inside the data's range, truth inside the data's range) of one method's interval: ``median``,
    ``mean`` or ``within``. The last is the ceiling of any interval inside the data: at lag 0.95 and n = 60 a
    series lies wholly on one side of its median in 5.6 % of draws."""
    z = ar1(rng, (n,), lag)
    x, u = log_errors(rng, z, k, lag, 0.0)
    e = np.exp(x)
    if kind == "within":
        level = SIGMA * sps.norm.ppf(share)
        ok = x <= level
        value, low, high = stats.proportion_ci(ok, errors=e)
        count = 100.0 * np.mean(ok)
        inside = 0.0 <= low <= count <= high <= 100.0 and value == count
        return low <= _share_truth(level, 0.0, u) <= high, inside, True
    low, high = stats.bootstrap_ci(e, kind)
    truth = _median_truth(0.0, u) if kind == "median" else _mean_truth(0.0, u)
    if kind == "median":  # between the order statistics of the seeds' errors
        lo_range, hi_range = np.mean(np.min(e, axis=0)), np.mean(np.max(e, axis=0))
    else:
        lo_range, hi_range = np.min(np.mean(e, axis=1)), np.max(np.mean(e, axis=1))
    est = stats.point_statistic(e, kind)
    inside = lo_range - 1e-12 <= low <= est <= high <= hi_range + 1e-12
    return low <= truth <= high, inside, lo_range <= truth <= hi_range


# --- comparisons ---------------------------------------------------------------------------------------------


def comparison(kind: str, rng, n: int, k: int, lag: float, effect: float = 0.0, share: float = 0.5,
               n_resamples: int = RESAMPLES) -> tuple[stats.Comparison, float]:
    """A planted comparison and its true difference: ``median``, ``mean``, ``within`` (a's share minus b's, in
    percentage points) or ``ratio`` (a's median over chance's, on the log scale). ``effect``: a's log errors
    shifted by it (0: no difference)."""
    z = ar1(rng, (n,), lag)
    if kind == "ratio":  # a trained method (k seeds) against chance (one run, its errors 3x a's, less alike)
        xa, ua = log_errors(rng, z, k, lag, effect)
        xb, _ = log_errors(rng, z, 1, lag, math.log(3.0), tau=0.0)
        c = stats.compare(np.exp(xa), np.exp(xb), "median", transform=np.log, n_resamples=n_resamples)
        truth = effect + (ua[0] if k == 1 else TAU ** 2 / 2) - math.log(3.0)
        return c, truth
    xa, ua = log_errors(rng, z, k, lag, effect)
    xb, ub = log_errors(rng, z, k, lag, 0.0)
    a, b = np.exp(xa), np.exp(xb)
    if kind == "within":
        level = SIGMA * sps.norm.ppf(share)
        c = stats.compare(a, b, stats.within(math.exp(level)), n_resamples=n_resamples)
        pop = 100.0 * (sps.norm.cdf((level - effect) / math.hypot(SIGMA, TAU)) - sps.norm.cdf(level / math.hypot(SIGMA, TAU)))
        return c, _population(k, ua, ub, lambda p, q: _share_truth(level, effect, p) - _share_truth(level, 0.0, q), pop)
    c = stats.compare(a, b, kind, n_resamples=n_resamples)
    truth = _median_truth if kind == "median" else _mean_truth
    scale = math.exp(TAU ** 2 / 2) * (1.0 if kind == "median" else math.exp(SIGMA ** 2 / 2))
    pop = scale * (math.exp(effect) - 1.0)
    return c, _population(k, ua, ub, lambda p, q: truth(effect, p) - truth(0.0, q), pop)


def paired(kind: str, rng, n: int, k: int, lag: float, level: float = 0.95, n_resamples: int = RESAMPLES,
           **kw) -> tuple[bool, bool, bool]:
    """(covered, finite, True) of a comparison's interval at ``level``."""
    c, truth = comparison(kind, rng, n, k, lag, n_resamples=n_resamples, **kw)
    low, high = c.interval(level)
    return low <= truth <= high, bool(np.isfinite(low) and np.isfinite(high)), True


INTERVALS = {
    "median": lambda rng, n, k, lag: single("median", rng, n, k, lag),
    "mean": lambda rng, n, k, lag: single("mean", rng, n, k, lag),
    "within 50%": lambda rng, n, k, lag: single("within", rng, n, k, lag, share=0.5),
    "within 10%": lambda rng, n, k, lag: single("within", rng, n, k, lag, share=0.1),
    "median a-b": lambda rng, n, k, lag: paired("median", rng, n, k, lag),
    "mean a-b": lambda rng, n, k, lag: paired("mean", rng, n, k, lag),
    "within a-b 50%": lambda rng, n, k, lag: paired("within", rng, n, k, lag, share=0.5),
    "within a-b 10%": lambda rng, n, k, lag: paired("within", rng, n, k, lag, share=0.1),
    "ratio to chance": lambda rng, n, k, lag: paired("ratio", rng, n, k, lag),
    "one-sided 90% (a-b)": lambda rng, n, k, lag: paired("median", rng, n, k, lag, level=0.90),
}
NOMINAL = {name: 0.90 if name.startswith("one-sided") else 0.95 for name in INTERVALS}


def coverage(name: str, n: int, k: int, lag: float, reps: int, seed: int = 0) -> tuple[float, float, float]:
    """(coverage, share of intervals inside the data's range or finite, share of truths inside the data's
    range: the ceiling) of one interval kind in one cell."""
    rng = np.random.default_rng([seed, n, k, int(round(100 * lag)), sorted(INTERVALS).index(name)])
    hits = np.array([INTERVALS[name](rng, n, k, lag) for _ in range(reps)], dtype=bool)
    return float(hits[:, 0].mean()), float(hits[:, 1].mean()), float(hits[:, 2].mean())


def wilson(hits: int, total: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson's interval of a Monte Carlo rate."""
    z = sps.norm.ppf(0.5 + level / 2)
    p = hits / total
    centre = (p + z * z / (2 * total)) / (1 + z * z / total)
    half = z * math.sqrt(p * (1 - p) / total + z * z / (4 * total * total)) / (1 + z * z / total)
    return centre - half, centre + half


# --- the family: signed false verdicts and power ---------------------------------------------------------------


def family_verdicts(rng, m: int, k: int, n: int, lag: float, effect: float = 0.0, kind: str = "median",
                    alpha: float = 0.05, n_resamples: int = RESAMPLES) -> list[str]:
    """The verdicts of m independent "a better than b" claims, Holm-adjusted as one family (``effect``: a's
    log errors shifted by it, negative = a better). A null family's signed false verdicts are its
    supported and reversed."""
    comparisons = [comparison(kind, rng, n, k, lag, effect=effect, n_resamples=n_resamples)[0] for _ in range(m)]
    sign = +1 if kind == "within" else -1
    tests = [stats.claim_test(c, "better", 0.0, sign) for c in comparisons]
    adjusted = stats.holm([t.p for t in tests])
    return [stats.verdict(c, "better", t, p, m, alpha, sign) for c, t, p in zip(comparisons, tests, adjusted)]


def fwer(families: int, m: int = 24, k: int = 3, n: int = 60, lag: float = 0.7, seed: int = 0,
         kind: str = "median") -> tuple[int, int]:
    """(families with any signed false verdict, families) under the null."""
    rng = np.random.default_rng([seed, m, k, n, int(round(100 * lag))])
    bad = sum(any(v in ("supported", "reversed") for v in family_verdicts(rng, m, k, n, lag, kind=kind))
              for _ in range(families))
    return bad, families


def mde_and_power(reps: int, k: int = 5, n: int = 200, lag: float = 0.5, m: int = 1, seed: int = 0,
                  factor: float = 2.0) -> tuple[float, float]:
    """(the median reported MDE of a median claim on null data, read at alpha / m with 80 % power; the share
    of claims whose true difference is ``factor`` x that MDE judged supported at alpha / m). NaN power where
    a lower median by that much is not plantable (the MDE of k = 3, n = 60, lag 0.7 at alpha / 24 is 2.4x
    the median itself)."""
    rng = np.random.default_rng([seed, k, n, int(round(100 * lag)), m])
    mde = float(np.median([comparison("median", rng, n, k, lag)[0].mde(0.05 / m) for _ in range(reps)]))
    scale = math.exp(TAU ** 2 / 2)  # the population difference of medians is scale * (exp(effect) - 1)
    if factor * mde >= scale:
        return mde, math.nan
    effect = math.log(1.0 - factor * mde / scale)  # a better by factor x the MDE
    hits = 0
    for _ in range(reps):
        c, _ = comparison("median", rng, n, k, lag, effect=effect)
        t = stats.claim_test(c, "better", 0.0)
        hits += stats.verdict(c, "better", t, min(1.0, m * t.p), m, 0.05) == "supported"
    return mde, hits / reps


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--reps", type=int, default=400, help="replicates per cell")
    parser.add_argument("--families", type=int, default=2000, help="null families of m = 24 claims")
    parser.add_argument("--kinds", nargs="*", default=list(INTERVALS))
    args = parser.parse_args()
    start = time.perf_counter()
    print(f"coverage over {args.reps} replicates per cell (nominal 0.95; one-sided rows 0.90), worst cell per kind last")
    print("| interval | n | k | " + " | ".join(f"lag {lag:g}" for lag in LAGS) + " |")
    print("|---|---|---|" + "---|" * len(LAGS))
    worst = {}
    for name in args.kinds:
        for n in SIZES:
            for k in SEEDS:
                cells = [coverage(name, n, k, lag, args.reps) for lag in LAGS]
                worst[name] = min([worst.get(name, (1.0, None))] + [(c, (n, k, lag)) for (c, _, _), lag in zip(cells, LAGS)])
                flags = [("" if inside == 1.0 else f" ({100 * (1 - inside):.1f} % outside)")
                         + ("" if ceiling > 0.97 else f" (ceiling {ceiling:.3f})") for _, inside, ceiling in cells]
                print(f"| {name} | {n} | {k} | " + " | ".join(f"{c:.3f}{f}" for (c, _, _), f in zip(cells, flags)) + " |",
                      flush=True)
    for name, (c, cell) in worst.items():
        lo, hi = wilson(round(c * args.reps), args.reps)
        print(f"worst {name}: {c:.3f} [{lo:.3f}, {hi:.3f}] at n, k, lag = {cell}")
    if args.families:
        # the cell, and the one where three seeds are most of the variance (the test's tail, stats.degrees_of_freedom)
        for n, lag, families in ((60, 0.7, args.families), (200, 0.0, args.families // 2)):
            bad, total = fwer(families, n=n, lag=lag)
            lo, hi = wilson(bad, total)
            print(f"family-wise signed false verdicts, m = 24, k = 3, n = {n}, lag {lag:g}: {bad} / {total} = "
                  f"{bad / total:.4f} [95 % Monte Carlo {lo:.4f}, {hi:.4f}]", flush=True)
        for k, n, lag, m in ((5, 200, 0.5, 1), (5, 200, 0.5, 24), (3, 60, 0.7, 24)):
            mde, power = mde_and_power(max(100, args.reps // 2), k, n, lag, m)
            print(f"power at 2x the reported MDE (median claim, k = {k}, n = {n}, lag {lag}, alpha / {m}; MDE "
                  f"{mde:.3f} of a median of 1): {power:.3f}")
    print(f"{time.perf_counter() - start:.0f} s")


if __name__ == "__main__":
    main()
