"""The seeds' claims as data (params.yaml ``report.claims``) and their verdicts on our own predictions.

Each claim reads "method ``a`` is better than method ``b`` on ``metric``", where every metric is an
error statistic over test images (lower is better). A claim the seed makes the other way round ("scaling
the loss hurts") is written with the better method as ``a``. How a claim is judged, and what each
verdict means, is in :mod:`posereg.stats`; the default list, with the seed, table and section each
claim comes from, is :data:`DEFAULT_CLAIMS_YAML`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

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


# Paste under ``report:`` as ``claims:`` (indented). Every metric is a median over test images: the seeds
# report means and "% within" figures, but a mean is inf as soon as one image fails, and a median is the
# statistic the seeds' own baseline papers use. ``margin`` (an equivalence margin, in the data's units:
# cm for the ultrasound capture, m for the room captures) is left out: set it where a tie is the claim.
DEFAULT_CLAIMS_YAML = """\
# --- seed 000: PoseNet/GoogLeNet on a forearm ultrasound capture, Table 3.2 and Chapter 3 ---
- a: posenet_bn
  b: posenet
  metric: position_error_median
  source: "000 Table 3.2, §3.2.1"
  statement: >-
    Position: batch norm after every conv instead of LRN improves PoseNet: within 2 cm 16.34% vs 5.52%,
    mean distance 4.02 cm vs 6.00 ("around 2x more accurate in terms of position").
- a: posenet_bn
  b: posenet
  metric: rotation_error_deg_median
  source: "000 Table 3.2, §3.2.1"
  statement: >-
    Rotation: batch norm instead of LRN improves PoseNet: within 10° 49.75% vs 29.98%, mean angle 13.19° vs
    19.95° ("around 1.5x more accurate in rotation").
- a: posenet_bn_l1
  b: posenet_bn
  metric: position_error_median
  source: "000 Table 3.2, §3.4.1"
  statement: >-
    Position: L1 loss instead of L2 (with batch norm) improves position: within 1 cm 10.65% vs 3.47%,
    within 2 cm 34.75% vs 16.34% ("the positional accuracy more than doubled"); mean 4.00 cm vs 4.02.
- a: posenet_bn_l1
  b: posenet_bn
  metric: rotation_error_deg_median
  source: "000 Table 3.2, §3.4.1"
  statement: >-
    Rotation: with L1 loss "angle accuracy slightly improved": within 10° 50.92% vs 49.75%; the seed's
    mean angle is worse, 14.42° vs 13.19°.
- a: posenet_bn
  b: posenet_bn_scaled_l2
  metric: position_error_median
  source: "000 Table 3.2, §3.3.1"
  statement: >-
    Position: weighting each pose element by 1/range in the L2 loss hurts ("scaling the loss function was
    detrimental", confirmed by two retrainings): within 2 cm 6.90% vs 16.34%, mean 5.13 cm vs 4.02.
- a: posenet_bn
  b: posenet_bn_scaled_l2
  metric: rotation_error_deg_median
  source: "000 Table 3.2, §3.3.1"
  statement: >-
    Rotation: the scaled L2 loss hurts rotation too: within 10° 44.83% vs 49.75%, mean 14.06° vs 13.19°.
- a: posenet_bn_l1
  b: posenet_bn_scaled_l1
  metric: position_error_median
  source: "000 Table 3.2, §3.4.2"
  statement: >-
    Position: the scaled L1 loss is "more or less the same" as unscaled L1 and "slightly went down": within
    1 cm 10.65% both, within 2 cm 35.56% vs 34.75%, mean 4.09 cm vs 4.00. The seed's numbers are a tie:
    "not supported" (given a margin) agrees with its conclusion that scaling "did not contribute".
- a: posenet_bn_l1
  b: posenet_bn_scaled_l1
  metric: rotation_error_deg_median
  source: "000 Table 3.2, §3.4.2"
  statement: >-
    Rotation: the scaled L1 loss is slightly worse than unscaled L1: within 10° 45.08% vs 50.92%, mean
    15.63° vs 14.42°.
- a: posenet_bn_large
  b: posenet_bn
  metric: position_error_median
  source: "000 Table 3.2, §3.5.1"
  statement: >-
    Position: a larger input (512 vs 256 px) improves the L2 model: within 2 cm 28.13% vs 16.34%, within
    1 cm 5.13% vs 3.47% (mean 4.16 cm vs 4.02).
- a: posenet_bn_large
  b: posenet_bn
  metric: rotation_error_deg_median
  source: "000 Table 3.2, §3.5.1"
  statement: >-
    Rotation: a larger input improves the L2 model: within 10° 52.87% vs 49.75%, mean 12.72° vs 13.19°.
- a: posenet_bn_l1
  b: posenet_bn_l1_large
  metric: position_error_median
  source: "000 Table 3.2, §3.5.2 and §3.7"
  statement: >-
    Position: with L1 loss the larger input is much worse ("unexpectedly poor", blamed on the curse of
    dimensionality): within 1 cm 2.37% vs 10.65%, mean 5.49 cm vs 4.00 (rotation also worse: within 10°
    25.80% vs 50.92%).
- a: posenet_bn
  b: posenet_bn_nodropout
  metric: position_error_median
  source: "000 Table 3.2"
  statement: >-
    Position: dropping dropout hurts (Table 3.2 only, no text): within 1 cm 1.78% vs 3.47%, within 2 cm
    8.95% vs 16.34%.
- a: posenet_bn
  b: posenet_bn_nodropout
  metric: rotation_error_deg_median
  source: "000 Table 3.2"
  statement: >-
    Rotation: dropping dropout hurts (Table 3.2 only, no text): within 10° 22.04% vs 49.75%.
# --- seed 001: SpaceYNet, ContextualNet and PoseNet on robot frames (RGB-D Scenes v2, LaSER) ---
- a: spaceynet_v1
  b: posenet
  metric: position_error_median
  source: "001 Fig 5.2 (§5.1.2.1), Fig 5.8 (§5.1.3.1), Abstract"
  statement: >-
    Position: SpaceYNet v.1 is closer to the ground truth than PoseNet on most test frames: RGB-D Scenes v2
    X 59.55%, Y 69.60%, Z 56.36%, 61.83% on average; LaSER 57.55% (Abstract: 58.42% and 56.06%). The seed
    counts per-axis wins, not error statistics; on yaw PoseNet was better on RGB-D, SpaceYNet on LaSER.
- a: spaceynet_v2
  b: spaceynet_v1
  metric: position_error_median
  source: "001 Fig 5.19, §5.1.3.2"
  statement: >-
    Position: two LSTMs before the pose regression (v.2) beat v.1 on LaSER: v.2 closer 67.5% of the time,
    Y axis 72.45% vs 27.55% (yaw 51.44% vs 48.56%, close to a tie).
- a: contextualnet
  b: posenet
  metric: position_error_median
  source: "001 §5.1.3.2, Figs 5.17-5.18"
  statement: >-
    Position: recurrent layers on PoseNet features (ContextualNet) give "less noise", "enhancing ... the old
    PoseNet's (now called ContextualNet) performance" on LaSER; the seed gives no number for this pair.
# --- seed 002: capsule networks for camera pose (small NORB, Shop Facade) ---
- a: posenet
  b: posecap
  metric: position_error_median
  source: "002 Table 4.7, §4.1.2"
  statement: >-
    Position: PoseCap "fell short" of PoseNet on Shop Facade: 6.49 vs 1.25 (m). (On small NORB, Table 4.3,
    PoseCap was better: azimuth/elevation MSE 5.45 vs 44.67.)
- a: posenet
  b: posecap
  metric: rotation_error_deg_median
  source: "002 Table 4.7, §4.1.2"
  statement: >-
    Rotation: PoseCap is worse than PoseNet on Shop Facade: 12.91° vs 7.33°.
- a: posecap_split
  b: posecap
  metric: position_error_median
  source: "002 Tables 4.5-4.7, §4.1.2"
  statement: >-
    Position: separate capsule networks for position and orientation (Caps-Pos-Net + Caps-Ori-Net) beat the
    joint PoseCap: 4.77 vs 6.49 (m).
- a: posecap_split
  b: posecap
  metric: rotation_error_deg_median
  source: "002 Tables 4.5-4.7, §4.1.2"
  statement: >-
    Rotation: the split networks beat the joint PoseCap, 5.45° vs 12.91°, and PoseNet's 7.33° ("a better
    accuracy for orientation than PoseNet").
- a: posecap
  b: emposecap
  metric: position_error_median
  source: "002 Appendix A.3, Table A.3"
  statement: >-
    Position (camera azimuth/elevation on small NORB): dynamic routing beats EM routing, MSE 5.45 vs 16.26
    (PoseNet 44.67); the seed blames EM's untuned hyperparameters.
# --- baselines: Sattler et al. 2019, as cited in seed 002 §1.2.2 and Table 1.1 ---
- a: retrieve
  b: posenet_bn
  metric: position_error_median
  source: "002 §1.2.2 (Sattler et al. 2019)"
  statement: >-
    Position: APR methods "did not consistently outperform a handcrafted image retrieval baseline", i.e.
    retrieval is at least as good: "supported" and "not supported" (a tie within the margin) agree with
    the claim, "reversed" contradicts it. Table 1.1 (Shop Facade): DenseVLAD 0.98 m vs PoseNet 1.19 m.
- a: localize
  b: posenet_bn
  metric: position_error_median
  source: "002 §1.2.2, Table 1.1 (Sattler et al. 2019)"
  statement: >-
    Position: APR methods are "significantly less accurate than structure-based methods"; Table 1.1 (Shop
    Facade): Active Search 0.01 m vs PoseNet 1.19 m.
- a: localize
  b: posenet_bn
  metric: rotation_error_deg_median
  source: "002 §1.2.2, Table 1.1 (Sattler et al. 2019)"
  statement: >-
    Rotation: structure-based localization is more accurate than APR; Table 1.1 (Shop Facade): Active
    Search 0.04° vs PoseNet 6.88°.
"""
