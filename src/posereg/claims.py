"""The theses' claims as data (params.yaml ``report.claims``) and their verdicts on our own predictions.

Each claim compares methods ``a`` and ``b`` on one statistic, the one its thesis states (:data:`METRICS`:
a median or mean error, a "% within" share, the small-NORB MSE), and is of one ``kind``: ``better`` (a
has the better statistic: the lower error, the higher share), ``tie`` (a and b within the margin of each
other) or ``no_worse`` (a not worse than b by more than the margin). The margin is fixed in advance, in
the statistic's units (``"0.5 cm"``, ``"2 pp"``, ``"1 deg"``, ``"1 deg2"``), with its reason: never
estimated from the data it judges. Each claim names the ``settings`` (capture kinds, :func:`setting_of`)
its thesis made it on; elsewhere it is only described. The default list, each claim citing its thesis,
table and the line of the thesis's text that gives its statistic, is ``claims.yaml`` beside this module
(:func:`read_claims`).

How a claim is judged (:func:`judge`), in order:

1. outside its setting, or a method not in this run: listed, not judged;
2. a method whose learning the audit could not judge, or a part (position, rotation) the audit does not
   judge on this capture: "not judged", with the reason. A method that did not learn is still judged,
   with a note (``at_chance``): "b better than a" where a stays at chance is a finding;
3. a trained method with one training seed: the difference and its image-level interval are shown as
   descriptive, with no verdict (training variation is unmeasured; a verdict needs two seeds or more
   of every trained method);
4. the rest form the family: each claim's p (:func:`posereg.stats.claim_test`) is Holm-adjusted over
   it and the verdict follows (:func:`posereg.stats.verdict`).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from importlib import resources

import numpy as np
import pandas as pd
import yaml

from posereg import stats
from posereg.errors import PoseregError
from posereg.params import Section


METRES = {"m": 1.0, "cm": 0.01, "mm": 0.001}  # a length unit in metres (capture.json's units)


@dataclass(frozen=True)
class Metric:
    column: str  # per-image error column of a predictions table
    statistic: str  # a name in stats.STATISTICS, or "within" (% of errors at most ``threshold``)
    part: str  # the part of the pose it measures: position or rotation (the learning audit's)
    unit: str  # the statistic's unit kind, which a margin is given in: length, deg, pp (percentage points), deg2
    threshold: float | None = None  # a "% within" bound: metres for a position, degrees for a rotation

    @property
    def expected_sign(self) -> int:
        """-1 when a lower statistic is better (an error), +1 when a higher one is (a share within a bound)."""
        return +1 if self.statistic == "within" else -1

    def statistic_for(self, units: str):
        """The statistic to compare on a run whose lengths are in ``units``."""
        if self.statistic != "within":
            return self.statistic
        return stats.within(self.threshold / METRES[units] if self.part == "position" else self.threshold)


AZEL_SQUARED = "azimuth_elevation_squared_error"  # per image (azimuth error² + elevation error²) / 2, deg²

METRICS: dict[str, Metric] = {
    "position_error_median": Metric("position_error", "median", "position", "length"),
    "rotation_error_deg_median": Metric("rotation_error_deg", "median", "rotation", "deg"),
    "position_error_mean": Metric("position_error", "mean", "position", "length"),
    "rotation_error_deg_mean": Metric("rotation_error_deg", "mean", "rotation", "deg"),
    # the ultrasound PoseNet thesis's Table 3.2: % of test images within 1 cm, 2 cm, 10 degrees
    "position_within_1cm": Metric("position_error", "within", "position", "pp", 0.01),
    "position_within_2cm": Metric("position_error", "within", "position", "pp", 0.02),
    "rotation_within_10deg": Metric("rotation_error_deg", "within", "rotation", "pp", 10.0),
    # the PoseCap thesis's small-NORB MSE of azimuth and elevation (a viewing-sphere capture only)
    "azimuth_elevation_mse": Metric(AZEL_SQUARED, "mean", "position", "deg2"),
}
MARGIN_UNITS = {"length": tuple(METRES), "deg": ("deg",), "pp": ("pp",), "deg2": ("deg2",)}

SETTINGS = ("ultrasound", "robot", "handheld", "turntable")
KEYS = ("a", "b", "metric", "kind", "settings", "source", "statement", "margin", "margin_reason", "statistic_source")
MIN_SEEDS = 2  # training seeds of every trained method a verdict needs (the seeds' variance needs two)
# the plans' bounds (the most seeds, the capture lengths), then how far a plan beyond them is searched (what a GPU
# could run)
PLAN_SEEDS, PLAN_FACTORS = 10, (1, 2, 4, 8)
FAR_SEEDS, FAR_FACTORS = 100, (1, 2, 4, 8, 16, 32, 64)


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
    """``a`` against ``b`` on ``metric``; ``margin`` in the statistic's units (lengths in metres), fixed in
    advance, 0 where a ``better`` claim sets none (then it can be supported or reversed, never read as a tie)."""

    a: str
    b: str
    metric: str
    source: str  # thesis and table or section
    statement: str
    kind: str = "better"
    settings: tuple[str, ...] = SETTINGS
    margin: float = 0.0
    margin_reason: str = ""
    statistic_source: str = ""  # where the thesis states its result in this statistic (its text's line)

    def margin_in(self, units: str) -> float:
        """The margin in the units of a run whose lengths are in ``units``."""
        return self.margin / METRES[units] if METRICS[self.metric].unit == "length" else self.margin

    @property
    def relation(self) -> str:
        return {"better": "better than", "tie": "ties with", "no_worse": "no worse than"}[self.kind]

    @property
    def name(self) -> str:
        return f"{self.a} {self.relation} {self.b}"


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


def _margin(entry: Section, metric: str, kind: str) -> tuple[float, str]:
    """The claim's margin in its statistic's units (lengths in metres) and its reason; a tie or no-worse claim
    needs one, a better claim may leave it out (0)."""
    value = entry.get("margin", None)
    units = MARGIN_UNITS[METRICS[metric].unit]
    expected = f"'<number> <unit>', a positive number in {' or '.join(units)} (the statistic's units), fixed in advance"
    if value is None:
        if kind != "better":
            raise entry.fail("margin", value, expected + f": a {kind} claim needs one")
        return 0.0, ""
    parts = value.split() if isinstance(value, str) else []
    try:
        number = float(parts[0]) if len(parts) == 2 and parts[1] in units else math.nan
    except ValueError:
        number = math.nan
    if not number > 0 or not math.isfinite(number):
        raise entry.fail("margin", value, expected)
    return number * METRES[parts[1]] if parts[1] in METRES else number, _text(entry, "margin_reason")


def _parse_claim(entry: Section, known_methods: list[str]) -> Claim:
    unknown = sorted(set(entry.data) - set(KEYS))
    if unknown:
        raise PoseregError(f"{entry.name}.{unknown[0]}: unknown key, expected only {', '.join(KEYS)}")
    a = entry.choice("a", known_methods)
    b = entry.choice("b", known_methods)
    if a == b:
        raise entry.fail("b", b, "a method other than a")
    metric, kind = entry.choice("metric", list(METRICS)), entry.choice("kind", list(stats.KINDS), "better")
    margin, reason = _margin(entry, metric, kind)
    cited = _text(entry, "statistic_source") if entry.get("statistic_source", None) is not None else ""
    return Claim(a, b, metric, _text(entry, "source"), _text(entry, "statement"), kind, _settings(entry), margin,
                 reason, cited)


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
    units: str  # the run's length unit (capture.json): a claim's margins and thresholds are converted to it
    alpha: float  # report.alpha: the family-wise error rate of the verdicts
    not_learned: dict[str, str] = field(default_factory=dict)  # method -> why its claims are not judged
    at_chance: set[str] = field(default_factory=set)  # methods that did not learn: judged, with a note
    unjudged_parts: set[str] = field(default_factory=set)  # parts the learning audit does not judge here
    source: str = ""  # capture.json's source: what a longer capture of it would be (the power plans)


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
    alpha: float = math.nan  # report.alpha, set by judge()
    note: str = ""  # e.g. that a method in it did not learn (the learning audit)

    @property
    def level(self) -> float:
        """The interval the claim's test reads: 1 - 2 alpha for a one-sided test (TOST, no worse: 90 % at alpha
        0.05, whose ends are the two one-sided bounds), 1 - alpha for a two-sided one (better)."""
        return 1.0 - (2.0 if self.claim.kind in ("tie", "no_worse") else 1.0) * self.alpha

    @property
    def interval(self) -> tuple[float, float]:
        return self.comparison.interval(self.level) if self.comparison else (math.nan, math.nan)

    def mde(self) -> float:
        """The smallest |a - b| this run detects with 80 % power at Bonferroni's alpha / m (m the family)."""
        if self.comparison is None:
            return math.nan
        return self.comparison.mde(self.alpha / max(self.family, 1))

    @property
    def plan_target(self) -> float:
        """The detectable difference that would decide the claim: its margin (a tie, or no worse, is decided once
        the detectable difference is under it), for a ``better`` claim the difference this run measured where
        that is larger (the claim is decided once a difference that size is detected with 80 % power)."""
        c = self.comparison
        if self.claim.kind == "better" and c is not None and np.isfinite(c.difference):
            return max(self.margin, abs(c.difference))
        return self.margin

    def design_mde(self, seeds: int, factor: int) -> float:
        """:meth:`mde` at another design, from this run's parts of the error: ``seeds`` training seeds and a
        capture ``factor`` times as long. The images' variance taken to fall as 1 / factor (the same
        correlation along a longer capture), the seeds' as 1 / seeds (the seeds' part measured with this
        run's seeds), and the runs' own noise on the images within it as 1 / (factor seeds); the degrees of
        freedom those of that design (stats.compare). NaN where nothing was measured."""
        c = self.comparison
        if c is None or not np.isfinite(c.se) or not np.isfinite(c.df):
            return math.nan
        k = max(c.seeds)
        q = 1.0 - self.alpha / max(self.family, 1) / 2.0
        v_images, v_run = c.se_images ** 2, c.se_runs ** 2 * k  # one run's own noise on these images
        v_seed = c.se_seeds ** 2 * k - v_run  # one seed's variance beyond it
        parts = v_images / factor, (v_seed + v_run / factor) / seeds
        at = dataclasses.replace(c, df=stats.degrees_of_freedom(parts[0], stats.image_df(c.trajectory) * factor,
                                                                parts[1], seeds - 1))
        return (at.quantile(q) + at.quantile(0.8)) * math.sqrt(sum(parts))

    def plans(self, max_seeds: int = PLAN_SEEDS, frame_factors: tuple[int, ...] = PLAN_FACTORS
              ) -> list[tuple[int, int]]:
        """The (training seeds, test-frame factor) pairs that bring :meth:`design_mde` under
        :attr:`plan_target`, fewest seeds per factor. Empty where no pair up to ``max_seeds`` seeds and the
        largest factor does, or nothing was measured."""
        c, target = self.comparison, self.plan_target
        if c is None or not target or not np.isfinite(c.se) or not np.isfinite(c.df):
            return []
        out = []
        for factor in frame_factors:
            if not self.design_mde(max_seeds, factor) < target:  # the most seeds do not: no fewer will
                continue
            for seeds in range(max(max(c.seeds), MIN_SEEDS), max_seeds + 1):
                if self.design_mde(seeds, factor) < target:
                    out.append((seeds, factor))
                    break
        return out

    def cheapest_plan(self, max_seeds: int = FAR_SEEDS, frame_factors: tuple[int, ...] = FAR_FACTORS
                      ) -> tuple[int, int] | None:
        """Where :meth:`plans` finds none within its bounds: the (seeds, factor) up to ``max_seeds`` and the
        largest factor with the least training (seeds x factor runs' worth, the time a plan costs at the same
        epochs), its first seed count per factor; None where none there decides it either."""
        found = self.plans(max_seeds, frame_factors)
        return min(found, key=lambda design: (design[0] * design[1], design[1])) if found else None

    @property
    def seed_share(self) -> float:
        """The seeds' share of the standard error's variance (0 with one seed): above half, more seeds help."""
        c = self.comparison
        if c is None or not np.isfinite(c.se) or c.se == 0:
            return math.nan
        return c.se_seeds ** 2 / c.se ** 2


def compare_claim(claim: Claim, predictions: dict[str, list[pd.DataFrame]], units: str,
                  paired_seeds: bool = True) -> Judged:
    """The comparison behind a claim (predictions: method -> one table per training seed, in capture order;
    ``units``: the run's length unit)."""
    metric = METRICS[claim.metric]
    for method in (claim.a, claim.b):
        if method not in predictions:
            raise PoseregError(f"claim {claim.name}: no predictions for {method!r}")
    if units not in METRES:
        raise PoseregError(f"claim {claim.name}: the capture's units {units!r} are not one of {', '.join(METRES)}")
    if metric.column == AZEL_SQUARED and AZEL_SQUARED not in predictions[claim.a][0].columns:
        return Judged(claim, "not judged", "azimuth and elevation are only measured on a viewing-sphere capture")
    errors_a = error_matrix(claim, claim.a, predictions[claim.a], metric.column)
    errors_b = _paired_images(claim, errors_a, error_matrix(claim, claim.b, predictions[claim.b], metric.column))
    a, b = errors_a.to_numpy(np.float64), errors_b.to_numpy(np.float64)
    statistic = metric.statistic_for(units)
    scored_a, scored_b = a, b
    if statistic == "mean":  # a mean has no value with a failure in it: the images both scored (stats.compare)
        scored_a, scored_b, left_out = stats.paired_complete(a, b)
        if len(scored_a) < 2:
            return Judged(claim, "not judged", f"fewer than 2 images that both {claim.a} and {claim.b} scored",
                          left_out=left_out)
    stat_b = stats.point_statistic(scored_b, statistic)
    if not np.isfinite(stats.point_statistic(scored_a, statistic)) or not np.isfinite(stat_b):
        return Judged(claim, "not judged", "a method failed on half of the test images or more")
    comparison = stats.compare(a, b, statistic, paired_seeds=paired_seeds)
    margin = claim.margin_in(units)
    return Judged(claim, "", comparison=comparison,
                  test=stats.claim_test(comparison, claim.kind, margin, metric.expected_sign),
                  margin=margin, stat_b=stat_b, left_out=comparison.left_out)


def judge(claims: list[Claim], predictions: dict[str, list[pd.DataFrame]], ctx: Context) -> list[Judged]:
    """Every claim on this run, in order (module docstring); the family Holm-adjusted together."""
    out = []
    for claim in claims:
        missing = [m for m in (claim.a, claim.b) if m not in predictions]
        if missing:
            out.append(Judged(claim, "outside setting", f"{missing[0]} is not in this run"))
            continue
        j = compare_claim(claim, predictions, ctx.units)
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
        if j.status in ("judged", "descriptive"):
            j.note = "; ".join(f"{m} did not learn (Learning audit)" for m in (claim.a, claim.b) if m in ctx.at_chance)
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
