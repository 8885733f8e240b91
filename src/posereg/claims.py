"""The theses' claims as data (params.yaml ``report.claims``) and their verdicts on our own predictions.

Each claim compares methods ``a`` and ``b`` on one error statistic (lower is better) and is of one
``kind``: ``better`` (a has the lower error), ``tie`` (a and b within the margin of each other) or
``no_worse`` (a not worse than b by more than the margin). The margin is a fraction of b's statistic
(``report.claim_margin``, or the claim's own ``margin``), so one file serves captures in metres and in
centimetres. Each claim names the ``settings`` (capture kinds, :func:`setting_of`) its thesis made it
on; elsewhere it is only described. The default list, each claim citing its thesis and table, is
``claims.yaml`` beside this module (:func:`read_claims`).

How a claim is judged (:func:`judge`), in order:

1. outside its setting, or a method not in this run: listed, not judged;
2. a method that did not learn (the learning audit), or a part (position, rotation) the audit does
   not judge on this capture: "not judged", with the reason;
3. a trained method with one training seed: the difference and its image-level interval are shown as
   descriptive, with no verdict (training variation is unmeasured; a verdict needs two seeds or more
   of every trained method);
4. the rest form the family: each claim's p (:func:`posereg.stats.claim_test`) is Holm-adjusted over
   it and the verdict follows (:func:`posereg.stats.verdict`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources

import numpy as np
import pandas as pd
import yaml

from posereg import stats
from posereg.errors import PoseregError
from posereg.params import Section


@dataclass(frozen=True)
class Metric:
    column: str  # per-image error column of a predictions table
    statistic: str  # a name in stats.STATISTICS
    part: str  # the part of the pose it measures: position or rotation (the learning audit's)
    expected_sign: int = -1  # stat(a) - stat(b) < 0 when a is better: lower error is better


AZEL_SQUARED = "azimuth_elevation_squared_error"  # per image (azimuth error² + elevation error²) / 2, deg²

METRICS: dict[str, Metric] = {
    "position_error_median": Metric("position_error", "median", "position"),
    "rotation_error_deg_median": Metric("rotation_error_deg", "median", "rotation"),
    "position_error_mean": Metric("position_error", "mean", "position"),
    "rotation_error_deg_mean": Metric("rotation_error_deg", "mean", "rotation"),
    # the PoseCap thesis's small-NORB MSE of azimuth and elevation (a viewing-sphere capture only)
    "azimuth_elevation_mse": Metric(AZEL_SQUARED, "mean", "position"),
}

SETTINGS = ("ultrasound", "robot", "handheld", "turntable")
KEYS = ("a", "b", "metric", "kind", "settings", "source", "statement", "margin")
MIN_SEEDS = 2  # training seeds of every trained method a verdict needs (the seeds' variance needs two)


def setting_of(capture: dict) -> str:
    """The capture kind of a run (capture.json), as claims name their settings (:data:`SETTINGS`)."""
    if capture.get("source") == "synthetic_ultrasound" or capture.get("format") == "plus":
        return "ultrasound"
    if capture.get("source") == "synthetic_turntable" or capture.get("viewing_sphere"):
        return "turntable"
    if capture.get("trajectory") == "robot":
        return "robot"
    return "handheld"  # the hand-held room, and camera data sets


@dataclass(frozen=True)
class Claim:
    """``a`` against ``b`` on ``metric``; ``margin``: a fraction of b's statistic, None for the default."""

    a: str
    b: str
    metric: str
    source: str  # thesis and table or section
    statement: str
    kind: str = "better"
    settings: tuple[str, ...] = SETTINGS
    margin: float | None = None

    @property
    def name(self) -> str:
        relation = {"better": "better than", "tie": "ties with", "no_worse": "no worse than"}[self.kind]
        return f"{self.a} {relation} {self.b}"


def _text(entry: Section, key: str) -> str:
    value = entry.get(key)
    if not isinstance(value, str) or not value.strip():
        raise entry.fail(key, value, "a non-empty string")
    return value.strip()


def _settings(entry: Section) -> tuple[str, ...]:
    value = entry.get("settings", list(SETTINGS))
    if not isinstance(value, list) or not value or any(v not in SETTINGS for v in value):
        raise entry.fail("settings", value, f"a non-empty list of {', '.join(SETTINGS)}")
    return tuple(value)


def _parse_claim(entry: Section, known_methods: list[str]) -> Claim:
    unknown = sorted(set(entry.data) - set(KEYS))
    if unknown:
        raise PoseregError(f"{entry.name}.{unknown[0]}: unknown key, expected only {', '.join(KEYS)}")
    a = entry.choice("a", known_methods)
    b = entry.choice("b", known_methods)
    if a == b:
        raise entry.fail("b", b, "a method other than a")
    margin = None if entry.get("margin", None) is None else entry.number("margin", min=0.0, exclusive=True)
    return Claim(a, b, entry.choice("metric", list(METRICS)), _text(entry, "source"), _text(entry, "statement"),
                 entry.choice("kind", list(stats.KINDS), "better"), _settings(entry), margin)


def parse_claims(entries, known_methods: set[str], name: str = "report.claims") -> list[Claim]:
    """Validate ``report.claims`` (a list of mappings); a bad entry raises naming ``report.claims[i].<key>``."""
    if not isinstance(entries, list):
        raise PoseregError(f"{name}: expected a list of claims, got {entries!r}")
    methods = sorted(known_methods)
    return [_parse_claim(Section(entry, f"{name}[{i}]"), methods) for i, entry in enumerate(entries)]


def read_claims(entries) -> list:
    """``report.claims``: ``theses`` (the theses' claims, claims.yaml in the package) or a list of claims."""
    if entries == "theses":
        return yaml.safe_load(resources.files("posereg").joinpath("claims.yaml").read_text(encoding="utf-8"))
    if not isinstance(entries, list):
        raise PoseregError(f"report.claims: expected 'theses' or a list of claims, got {entries!r}")
    return entries


# --- per-image errors ---------------------------------------------------------------------------------------


def error_matrix(claim: Claim, method: str, tables: list[pd.DataFrame], column: str) -> pd.DataFrame:
    """Per-image errors of one method: index = image in the first table's (capture) order, a column per seed."""
    where = f"claim {claim.name}: {method}"
    if not tables:
        raise PoseregError(f"{where}: no predictions")
    columns = []
    for seed, table in enumerate(tables):
        missing = [c for c in ("image", column) if c not in table.columns]
        if missing:
            raise PoseregError(f"{where}: predictions table {seed} has no column {missing[0]!r}")
        if table["image"].duplicated().any():
            raise PoseregError(f"{where}: predictions table {seed} lists image "
                               f"{table['image'][table['image'].duplicated()].iloc[0]!r} twice")
        columns.append(table.set_index("image")[column].rename(seed))
    first = columns[0].index
    for seed, col in enumerate(columns[1:], start=1):
        if set(col.index) != set(first):
            raise PoseregError(f"{where}: seed {seed} was tested on other images than seed 0")
    return pd.concat([c.loc[first] for c in columns], axis=1)


def _paired_images(claim: Claim, errors_a: pd.DataFrame, errors_b: pd.DataFrame) -> pd.DataFrame:
    only_a, only_b = errors_a.index.difference(errors_b.index), errors_b.index.difference(errors_a.index)
    if len(only_a) or len(only_b):
        example = only_a[0] if len(only_a) else only_b[0]
        raise PoseregError(f"claim {claim.name}: the methods were tested on different images "
                           f"({len(only_a)} only in {claim.a}, {len(only_b)} only in {claim.b}, e.g. {example!r})")
    return errors_b.loc[errors_a.index]


# --- judging ------------------------------------------------------------------------------------------------


@dataclass
class Context:
    """What a run tells the claims beyond the predictions."""

    setting: str  # :func:`setting_of` the run's capture
    trained: set[str]  # the methods that are trained variants (the rest are baselines, one run each)
    margin: float  # report.claim_margin: the default margin, a fraction of b's statistic
    alpha: float  # report.alpha: the family-wise error rate of the verdicts
    not_learned: dict[str, str] = field(default_factory=dict)  # method -> why its claims are not judged
    unjudged_parts: set[str] = field(default_factory=set)  # parts the learning audit does not judge here


@dataclass
class Judged:
    """One claim on this run: its comparison (None where not compared) and what may be concluded."""

    claim: Claim
    status: str  # judged | descriptive | not judged | outside setting
    reason: str = ""
    comparison: stats.Comparison | None = None
    test: stats.Test | None = None
    margin: float = math.nan  # in the statistic's units
    stat_b: float = math.nan
    left_out: int = 0  # images left out of a mean comparison (a method failed them)
    p_adjusted: float = math.nan
    verdict: str = ""
    family: int = 0  # claims judged together (for a descriptive one: those that would be, with seeds)
    alpha: float = 0.05

    @property
    def interval(self) -> tuple[float, float]:
        return self.comparison.interval() if self.comparison else (math.nan, math.nan)

    def mde(self) -> float:
        """The smallest |a - b| this run detects with 80 % power at Bonferroni's alpha / m (m the family)."""
        if self.comparison is None:
            return math.nan
        return self.comparison.mde(self.alpha / max(self.family, 1))

    @property
    def seed_share(self) -> float:
        """The seeds' share of the standard error's variance (0 with one seed): above half, more seeds help."""
        c = self.comparison
        if c is None or not np.isfinite(c.se) or c.se == 0:
            return math.nan
        return c.se_seeds ** 2 / c.se ** 2


def compare_claim(claim: Claim, predictions: dict[str, list[pd.DataFrame]], margin_fraction: float,
                  paired_seeds: bool = True) -> Judged:
    """The comparison behind a claim (predictions: method -> one table per training seed, in capture order)."""
    metric = METRICS[claim.metric]
    for method in (claim.a, claim.b):
        if method not in predictions:
            raise PoseregError(f"claim {claim.name}: no predictions for {method!r}")
    if metric.column == AZEL_SQUARED and AZEL_SQUARED not in predictions[claim.a][0].columns:
        return Judged(claim, "not judged", "azimuth and elevation are only measured on a viewing-sphere capture")
    errors_a = error_matrix(claim, claim.a, predictions[claim.a], metric.column)
    errors_b = _paired_images(claim, errors_a, error_matrix(claim, claim.b, predictions[claim.b], metric.column))
    a, b, left_out = errors_a.to_numpy(np.float64), errors_b.to_numpy(np.float64), 0
    if metric.statistic == "mean":  # a mean has no value with a failure in it: the images both scored
        a, b, left_out = stats.paired_complete(a, b)
        if len(a) < 2:
            return Judged(claim, "not judged", f"fewer than 2 images that both {claim.a} and {claim.b} scored",
                          left_out=left_out)
    stat_b = stats.point_statistic(b, metric.statistic)
    if not np.isfinite(stats.point_statistic(a, metric.statistic)) or not np.isfinite(stat_b):
        return Judged(claim, "not judged", "a method failed on half of the test images or more")
    margin = (claim.margin if claim.margin is not None else margin_fraction) * abs(stat_b)
    comparison = stats.compare(a, b, metric.statistic, paired_seeds=paired_seeds)
    return Judged(claim, "", comparison=comparison,
                  test=stats.claim_test(comparison, claim.kind, margin, metric.expected_sign),
                  margin=margin, stat_b=stat_b, left_out=left_out)


def judge(claims: list[Claim], predictions: dict[str, list[pd.DataFrame]], ctx: Context) -> list[Judged]:
    """Every claim on this run, in order (module docstring); the family Holm-adjusted together."""
    out = []
    for claim in claims:
        missing = [m for m in (claim.a, claim.b) if m not in predictions]
        if missing:
            out.append(Judged(claim, "outside setting", f"{missing[0]} is not in this run"))
            continue
        j = compare_claim(claim, predictions, ctx.margin)
        if ctx.setting not in claim.settings:
            j.status, j.reason = "outside setting", (f"made on {' / '.join(claim.settings)}, this run is "
                                                     f"{ctx.setting}")
        elif j.status:
            pass  # not comparable (failures): compare_claim said why
        elif (reason := _not_learned(claim, ctx)):
            j.status, j.reason = "not judged", reason
        elif (few := [m for m in (claim.a, claim.b) if m in ctx.trained
                      and j.comparison.seeds[(claim.a, claim.b).index(m)] < MIN_SEEDS]):
            j.status, j.reason = "descriptive", (f"{few[0]} has one training seed: a verdict needs {MIN_SEEDS} or "
                                                 "more of each trained method (`seeds: [0, 1, 2]`)")
        else:
            j.status = "judged"
        out.append(j)
    family = [j for j in out if j.status == "judged"]
    for j in out:
        j.alpha, j.family = ctx.alpha, sum(k.status in ("judged", "descriptive") for k in out)
    for j, p in zip(family, stats.holm([j.test.p for j in family])):
        j.p_adjusted, j.family = p, len(family)
        metric = METRICS[j.claim.metric]
        j.verdict = stats.verdict(j.comparison, j.claim.kind, j.test, p, len(family), ctx.alpha,
                                  metric.expected_sign)
    return out


def _not_learned(claim: Claim, ctx: Context) -> str:
    part = METRICS[claim.metric].part
    if part in ctx.unjudged_parts:
        return f"{part} is not judged on this capture (Learning audit)"
    for m in (claim.a, claim.b):
        if m in ctx.not_learned:
            return f"{m} {ctx.not_learned[m]}"
    return ""


def verdict_counts(judged: list[Judged]) -> dict[str, int]:
    counts: dict[str, int] = {}
    for j in judged:
        key = j.verdict if j.status == "judged" else j.status
        counts[key] = counts.get(key, 0) + 1
    return counts
