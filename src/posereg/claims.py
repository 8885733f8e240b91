"""The seeds' claims as data (params.yaml ``report.claims``) and their verdicts on our own predictions.

Each claim reads "method ``a`` is better than method ``b`` on ``metric``", where every metric is an
error statistic over test images (lower is better). A claim the seed makes the other way round ("scaling
the loss hurts") is written with the better method as ``a``. How a claim is judged, and what each
verdict means, is in :mod:`posereg.stats`; the default list, with the seed, table and section each
claim comes from, is ``claims.yaml`` beside this module (:func:`read_claims`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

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
    expected_sign: int = -1  # stat(a) - stat(b) < 0 when a is better: lower error is better


METRICS: dict[str, Metric] = {
    "position_error_median": Metric("position_error", "median"),
    "rotation_error_deg_median": Metric("rotation_error_deg", "median"),
    "position_error_mean": Metric("position_error", "mean"),
    "rotation_error_deg_mean": Metric("rotation_error_deg", "mean"),
}

KEYS = ("a", "b", "metric", "source", "statement", "margin")


@dataclass(frozen=True)
class Claim:
    """``a`` is claimed better than ``b`` on ``metric``; ``margin``: equivalence margin in the metric's units."""

    a: str
    b: str
    metric: str
    source: str  # seed and table or section, e.g. "000 Table 3.2, §3.2.1"
    statement: str
    margin: float | None = None


def _text(entry: Section, key: str) -> str:
    value = entry.get(key)
    if not isinstance(value, str) or not value.strip():
        raise entry.fail(key, value, "a non-empty string")
    return value.strip()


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
                 margin)


def parse_claims(entries, known_methods: set[str], name: str = "report.claims") -> list[Claim]:
    """Validate ``report.claims`` (a list of mappings); a bad entry raises naming ``report.claims[i].<key>``."""
    if not isinstance(entries, list):
        raise PoseregError(f"{name}: expected a list of claims, got {entries!r}")
    methods = sorted(known_methods)
    return [_parse_claim(Section(entry, f"{name}[{i}]"), methods) for i, entry in enumerate(entries)]


def _error_matrix(claim: Claim, method: str, tables: list[pd.DataFrame], column: str) -> pd.DataFrame:
    """Per-image errors of one method: index = image, one column per seed (table)."""
    where = f"claim {claim.a} vs {claim.b}: {method}"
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
    first = set(columns[0].index)
    for seed, col in enumerate(columns[1:], start=1):
        if set(col.index) != first:
            raise PoseregError(f"{where}: seed {seed} was tested on other images than seed 0")
    return pd.concat(columns, axis=1).sort_index()


def _paired_images(claim: Claim, errors_a: pd.DataFrame, errors_b: pd.DataFrame) -> pd.DataFrame:
    only_a, only_b = errors_a.index.difference(errors_b.index), errors_b.index.difference(errors_a.index)
    if len(only_a) or len(only_b):
        example = only_a[0] if len(only_a) else only_b[0]
        raise PoseregError(f"claim {claim.a} vs {claim.b}: the methods were tested on different images "
                           f"({len(only_a)} only in {claim.a}, {len(only_b)} only in {claim.b}, e.g. {example!r})")
    return errors_b.loc[errors_a.index]


def _per_seed(errors: np.ndarray, statistic: str) -> np.ndarray:
    return np.array([stats.point_statistic(errors[:, k], statistic) for k in range(errors.shape[1])])


def evaluate_claim(
    claim: Claim, predictions: dict[str, list[pd.DataFrame]], *, n_resamples: int = 2000, seed: int = 0,
    level: float = 0.95, alpha: float = 0.05,
) -> dict:
    """Judge one claim on predictions tables (method -> one table per training seed; a baseline has one).

    Always paired over the common test images (:func:`stats.paired_difference`; a method with several
    seeds contributes the mean over seeds of its statistic). When both methods have the same number >= 2
    of seeds, the reported comparison is over seeds instead (:func:`stats.paired_over_seeds`, seed i of
    a with seed i of b), as seed-to-seed variation is then measured; the image-level one stays under
    ``over_images``.
    """
    metric = METRICS[claim.metric]
    for method in (claim.a, claim.b):
        if method not in predictions:
            raise PoseregError(f"claim {claim.a} vs {claim.b}: no predictions for {method!r}")
    errors_a = _error_matrix(claim, claim.a, predictions[claim.a], metric.column)
    errors_b = _paired_images(claim, errors_a, _error_matrix(claim, claim.b, predictions[claim.b], metric.column))
    a, b = errors_a.to_numpy(np.float64), errors_b.to_numpy(np.float64)
    images = stats.paired_difference(a, b, metric=metric.statistic, n_resamples=n_resamples, seed=seed, level=level)
    primary = images
    if a.shape[1] == b.shape[1] >= 2:
        primary = stats.paired_over_seeds(_per_seed(a, metric.statistic), _per_seed(b, metric.statistic), level)
    return {
        "a": claim.a, "b": claim.b, "metric": claim.metric, "source": claim.source, "statement": claim.statement,
        "n_images": images.n, "n_seeds": min(a.shape[1], b.shape[1]),
        "n_seeds_a": a.shape[1], "n_seeds_b": b.shape[1],
        "difference": primary.difference, "low": primary.low, "high": primary.high, "p_value": primary.p_value,
        "test": primary.test,
        "verdict": stats.verdict(primary.low, primary.high, primary.p_value, metric.expected_sign, alpha,
                                 claim.margin),
        "over_images": {"difference": images.difference, "low": images.low, "high": images.high,
                        "p_value": images.p_value},
    }


SEEDS_CLAIMS = Path(__file__).with_name("claims.yaml")  # report.claims: seeds


def read_claims(entries) -> list:
    """``report.claims``: ``seeds`` (the seeds' claims, claims.yaml beside this module) or a list of claims."""
    if entries == "seeds":
        return yaml.safe_load(SEEDS_CLAIMS.read_text())
    if not isinstance(entries, list):
        raise PoseregError(f"report.claims: expected 'seeds' or a list of claims, got {entries!r}")
    return entries
