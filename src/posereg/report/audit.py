"""The learning audit (DESIGN.md, Judging a number): whether each variant learned, against the chance
baseline, and how far it is from image retrieval."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from posereg import io, stats
from posereg.baselines import BASELINES
from posereg.chance import CHANCE
from posereg.report.load import Method, errors_of
from posereg.settings import Report
from posereg.text import fmt, markdown_table

RETRIEVAL = "retrieve"  # the name of the baseline a regressor is compared against first (Sattler et al. 2019)

PART_KEYS = {"position": "position_error_median", "rotation": "rotation_error_deg_median"}


@dataclass(frozen=True)
class ChanceRule:
    """When a variant counts as having learned: each median error at most ``factor`` x the chance baseline's.

    Where chance's median rotation error is under ``min_rotation_deg`` (a translation-only capture,
    nothing to learn in rotation) only the position counts, and likewise for position below
    ``min_position`` (a rotation-only capture; in data units). Where the labels' own errors against
    the truth are known (``label_error``: SfM against the renderer, a simulated tracker's noise), a
    part counts only where chance's median is above that error / ``factor``: a predictor of the true
    poses scores the labels' error, so below that not even it could pass.
    """

    factor: float  # report.chance_factor
    min_rotation_deg: float  # report.chance_min_rotation_deg
    min_position: float  # report.chance_min_position
    label_error: dict | None = None  # position_median (data units), rotation_median_deg

    @classmethod
    def of(cls, r: Report, label_error: dict | None = None) -> "ChanceRule":
        """The rule of the ``report`` settings ``r``."""
        return cls(r.chance_factor, r.chance_min_rotation_deg, r.chance_min_position, label_error)

    def ratios(self, m: Method, chance: Method) -> tuple[float | None, float | None]:
        """Median position and rotation errors of ``m`` over chance's (None where that part does not count)."""
        out = []
        for part, key in PART_KEYS.items():
            # a variant trained on the other part only (Caps-Pos-Net, Caps-Ori-Net) is not judged on it
            counts = self.counts(part, chance) and m.part in ("both", part)
            out.append(m.metrics[key] / chance.metrics[key] if counts else None)
        return out[0], out[1]

    def counts(self, part: str, chance: Method) -> bool:
        """Whether ``part`` is judged on this capture: chance's median is above the floor (a part that does
        not move at all, chance exact up to rounding, has nothing to learn either)."""
        ref = chance.metrics.get(PART_KEYS[part])
        return ref is not None and np.isfinite(ref) and ref > self.floor(part) and ref > 1e-9

    def floor(self, part: str) -> float:
        """Chance's median error of ``part`` at or under which the part is not judged."""
        own = self.min_position if part == "position" else self.min_rotation_deg
        noise = (self.label_error or {}).get("position_median" if part == "position" else "rotation_median_deg")
        return max(own, noise / self.factor) if noise is not None else own

    def shown(self, m: Method, chance: Method) -> list:
        """The audit's two ratio cells: ``ratios``, and where a part is under its floor the ratio anyway, in
        parentheses (a variant much worse than the constant on a part that barely moves is still seen)."""
        cells = []
        for ratio, (part, key) in zip(self.ratios(m, chance), PART_KEYS.items()):
            ref, got = chance.metrics.get(key, np.nan), m.metrics.get(key, np.nan)
            if ratio is None and m.part in ("both", part) and np.isfinite(ref) and ref > 1e-9:
                ratio = f"({fmt(got / ref)})"
            cells.append(ratio)
        return cells

    def status(self, m: Method, chance: Method) -> str:
        """``learned`` (every judged part at most ``factor`` x chance's), ``not learned``, or ``not judged``
        (no part of it is judged on this capture: nothing says whether it learned)."""
        judged = [r for r in self.ratios(m, chance) if r is not None]
        if not judged:
            return "not judged"
        return "learned" if all(r <= self.factor for r in judged) else "not learned"


def find(methods: list[Method], name: str) -> Method | None:
    """The method called ``name``, or None where it is not in this run."""
    return next((m for m in methods if m.name == name), None)


def _ratio_cell(m: Method, chance: Method, column: str, shown) -> str:
    """``ratio [low, high]`` of m's median over chance's (a log-ratio comparison, :func:`posereg.stats.compare`);
    the audit's parentheses kept where the part is not judged."""
    if shown is None:
        return "–"
    images = chance.predictions["image"].tolist()
    c = stats.compare(errors_of(m, column, images), errors_of(chance, column, images), "median", transform=np.log)
    low, high = (np.exp(v) for v in c.interval())
    text = f"{fmt(float(np.exp(c.difference)))} [{fmt(low)}, {fmt(high)}]"
    return f"({text})" if isinstance(shown, str) else text


def median_difference(m: Method, other: Method, column: str) -> stats.Comparison:
    """median(m) - median(other) of ``column`` on the same test images (``other``'s), a paired comparison."""
    images = other.predictions["image"].tolist()
    return stats.compare(errors_of(m, column, images), errors_of(other, column, images), "median")


def _difference_cell(m: Method, other: Method | None, column: str) -> str:
    """``median(m) - median(other) [low, high]`` on the same images, or – without ``other``."""
    if other is None:
        return "–"
    c = median_difference(m, other, column)
    low, high = c.interval()
    return f"{fmt(c.difference)} [{fmt(low)}, {fmt(high)}]"


def learning_audit(methods: list[Method], rule: ChanceRule) -> tuple[str, dict[str, str]]:
    """Per variant: optimiser steps, training loss first -> last, validation loss, median errors / chance's
    (with intervals), the paired difference to retrieval, and the verdict.

    Returns the markdown table and each variant's status (:meth:`ChanceRule.status`; empty without ``mean``).
    """
    chance = find(methods, CHANCE)
    if chance is None:
        return "No chance baseline (`mean` in `report.baselines`): learning cannot be judged.", {}
    retrieval = find(methods, RETRIEVAL)
    rows, status = [], {}
    for m in (m for m in methods if m.kind == "variant"):
        loss = m.curves.get("train/loss")
        first, last = (loss.iloc[0, -1], loss.iloc[-1, -1]) if loss is not None and len(loss) else (None, None)
        val = m.training.get("best_val_loss")
        if val is None and "val/loss" in m.curves and len(m.curves["val/loss"]):
            val = m.curves["val/loss"].iloc[-1, -1]
        status[m.name] = rule.status(m, chance)
        cells = [_ratio_cell(m, chance, column, shown) for column, shown in zip(io.ERRORS, rule.shown(m, chance))]
        cells += [_difference_cell(m, retrieval, column) for column in io.ERRORS]
        verdict = {"learned": "learned", "not judged": "not judged (no part judged on this capture)"}.get(
            status[m.name], f"**not {1 / rule.factor:g}x better than chance**")
        rows.append([m.name, m.training.get("steps"), m.training.get("epochs_run"), first, last, val, *cells, verdict])
    label = BASELINES.entry(RETRIEVAL, "report.baselines").label
    header = ["variant", "steps", "epochs", "train loss first", "train loss last", "val loss",
              "median pos / chance [95 %]", "median rot / chance [95 %]", f"median pos − {label} [95 %]",
              f"median rot − {label} [95 %] (deg)", "verdict"]
    return markdown_table(header, rows), status
