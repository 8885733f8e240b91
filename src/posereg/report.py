"""The report reviewers audit: every number comes from results/*/metrics.json, and the lineage
section ties it to the data hashes and params in dvc.lock.

Sections: dataset summary, SfM label quality, the seed-000-style threshold table with means
and medians, further metrics, the per-axis head-to-head matrix (seed 001 Figs 5.2, 5.8, 5.19),
figures (error CDFs, per-axis predictions along the test sequence (Fig 5.3), top view
(Fig 5.13), accumulated error (Fig 5.4), training curves, depth (Fig 5.5), feature
visualisations (seed 002 §5.1.1)), and lineage (git commit, dvc.lock hashes and params, the DAG).
"""

from __future__ import annotations

import base64
import html
import itertools
import re
import subprocess
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import yaml

from posereg import io, stats
from posereg.chance import CHANCE
from posereg.claims import (AZEL_SQUARED, MIN_SEEDS, Context, Judged, judge, parse_claims, read_claims, setting_of,
                            verdict_counts)
from posereg.published import load_published
from posereg.data import load_images
from posereg.errors import PoseregError
from posereg.metrics import (AXES, AZEL_MSE, across_seeds, axis_errors, azimuth_elevation_errors, azimuth_elevation_squared,
                             head_to_head, read_angle_error, read_thresholds, shown_within, sphere_target)
from posereg.params import Section, run_dir

RETRIEVAL = "retrieve"  # the baseline a regressor is compared against first (Sattler et al. 2019)



def fmt(value) -> str:
    """How every number appears in the report (tests parse it back)."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, (float, np.floating)):
        if not np.isfinite(value):
            return "inf" if value > 0 else "nan"
        return f"{value:.4g}"
    return str(value)


def markdown_table(header: list[str], rows: list[list]) -> str:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(fmt(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


@dataclass
class Method:
    """One method of the report: a variant (trained once per seed) or a baseline (one run).

    ``metrics`` are the method's numbers: a single run's metrics.json, or for several seeds their
    means with t-intervals (:func:`posereg.metrics.across_seeds`). ``runs`` holds each run's predictions
    (one table per seed, paired by image); ``predictions``, ``curves`` and ``training`` are the first
    seed's, for the figures.
    """

    name: str
    metrics: dict
    predictions: pd.DataFrame
    kind: str  # "variant" or "baseline"
    curves: dict[str, pd.DataFrame] = field(default_factory=dict)
    training: dict = field(default_factory=dict)  # dvclive's summary (steps, epochs_run, ...) for variants
    arch: str | None = None
    seeds: list[int] = field(default_factory=list)  # the training seeds of a variant; empty for a baseline
    runs: list[pd.DataFrame] = field(default_factory=list)
    folder: Path | None = None  # the first run's results folder
    part: str = "both"  # what a variant was trained on: both, or only position or rotation (combined at evaluation)
    budget: dict = field(default_factory=dict)  # a variant's steps, epochs, parameters, input size (:func:`budget`)

    def __post_init__(self):
        if not self.runs:
            self.runs = [self.predictions]


def _read_run(folder: Path) -> tuple[dict, pd.DataFrame]:
    metrics = io.read_json(folder / "metrics.json")
    return metrics, io.read_table(folder / "predictions.csv", io.PREDICTION_COLUMNS)


def _read_live(folder: Path) -> tuple[dict[str, pd.DataFrame], dict]:
    curves = {}
    plots = folder / "plots" / "metrics"
    for tsv in sorted(plots.rglob("*.tsv")) if plots.is_dir() else []:
        curves[tsv.relative_to(plots).with_suffix("").as_posix()] = pd.read_csv(tsv, sep="\t")
    summary = folder / "metrics.json"
    return curves, io.read_json(summary) if summary.exists() else {}


def _paired_runs(name: str, folders: list[Path], tables: list[pd.DataFrame]) -> list[pd.DataFrame]:
    first = tables[0]["image"].tolist()
    for folder, table in zip(folders[1:], tables[1:]):
        if sorted(table["image"]) != sorted(first):
            raise PoseregError(f"{folder / 'predictions.csv'}: not the test images of {folders[0]}; "
                               f"expected every seed of {name} scored on the same split")
    return [t.set_index("image").loc[first].reset_index() for t in tables]


def load_methods(results_dir: Path, variants: dict[str, str], baselines: list[str], live_dir: Path,
                 seeds: list[int], thresholds: list, parts: dict[str, str] | None = None,
                 models_dir: Path | None = None) -> list[Method]:
    """Each variant (name -> arch) from results/variants/<variant>/seed<s>/ for every seed, then each baseline
    from results/<baseline>/. ``parts``: the variants trained on one part of the pose only (name -> position
    or rotation), which the learning audit judges on that part. ``models_dir``: where the first seed's
    model.pt of each variant is, for its parameter count and input size (:func:`budget`)."""
    methods = []
    for name, arch in variants.items():
        folders = [run_dir(results_dir / "variants", name, s) for s in seeds]
        runs = [_read_run(f) for f in folders]
        tables = _paired_runs(name, folders, [t for _, t in runs])
        metrics = runs[0][0]
        if len(seeds) > 1:
            pos, rot = (np.stack([t[c].to_numpy(float) for t in tables], axis=1) for c in io.ERRORS)
            metrics = across_seeds([m for m, _ in runs], pos, rot, thresholds)
        curves, training = _read_live(run_dir(live_dir, name, seeds[0]))
        methods.append(Method(name, metrics, tables[0], "variant", curves, training, arch, list(seeds), tables,
                              folders[0], (parts or {}).get(name, "both"),
                              budget(training, models_dir and run_dir(models_dir, name, seeds[0]) / "model.pt")))
    for name in baselines:
        metrics, table = _read_run(results_dir / name)
        if not applies(metrics):
            continue
        methods.append(Method(name, metrics, table, "baseline", folder=results_dir / name))
    if not methods:
        raise PoseregError("report: no methods to report; expected models in params.yaml")
    return methods


def budget(training: dict, model_path: Path | None) -> dict:
    """A variant's training budget: optimiser steps and epochs (dvclive's summary), parameters and input size
    (its model.pt, where there is one: a combination of two variants has none)."""
    out = {"steps": training.get("steps"), "epochs": training.get("epochs_run")}
    if model_path is not None and Path(model_path).exists():
        import torch

        ckpt = torch.load(model_path, map_location="cpu", weights_only=True)
        out["parameters"] = int(sum(v.numel() for k, v in ckpt["state_dict"].items()
                                    if v.is_floating_point() and not k.endswith(("running_mean", "running_var"))))
        out["image_size"] = ckpt.get("image_size")
    return out


BUDGET_KEYS = {"steps": ("steps", 0.1), "epochs": ("ep", 0.0), "parameters": ("M", 0.1), "image_size": ("px", 0.0)}


def _budget_value(key: str, value) -> str:
    return f"{value / 1e6:.3g} M" if key == "parameters" else f"{value} {BUDGET_KEYS[key][0]}"


def budget_text(b: dict) -> str:
    """``1260 steps, 42 ep, 12.3 M, 64 px`` (what is known of it); ``–`` for a baseline."""
    return ", ".join(_budget_value(k, b[k]) for k in BUDGET_KEYS if b.get(k)) or "–"


def budget_differences(a: dict, b: dict) -> list[str]:
    """What differs between two variants' budgets: steps or parameters by over 10 %, epochs, input size."""
    return [f"{_budget_value(k, a[k])} vs {_budget_value(k, b[k])}" for k, (_, rel) in BUDGET_KEYS.items()
            if a.get(k) and b.get(k) and abs(a[k] - b[k]) > rel * max(a[k], b[k])]


def applies(metrics: dict) -> bool:
    """Whether a baseline's metrics.json scores it on this data (localize writes ``applicable: false`` without a camera)."""
    return metrics.get("applicable") is not False


def not_applicable(results_dir: Path, baselines: list[str]) -> dict[str, str]:
    """The baselines that do not apply to this data (``applicable: false`` in their metrics.json), and why.

    They are left out of every table, figure and claim and named once in the Summary: an image a
    method cannot even attempt is not a failure of it.
    """
    found = {}
    for name in baselines:
        metrics = io.read_json(Path(results_dir) / name / "metrics.json")
        if not applies(metrics):
            found[name] = metrics.get("note", "does not apply to this data")
    return found


def threshold_table(methods: list[Method], units: str, within: list[str]) -> str:
    cols = ["position_error_mean", "position_error_median", "rotation_error_deg_mean", "rotation_error_deg_median"]
    header = ["method", "count", "failed", *[f"% {k}" for k in within],
              f"mean pos ({units})", f"median pos ({units})", "mean rot (deg)", "median rot (deg)"]
    rows = [[m.name, m.metrics.get("count"), m.metrics.get("failed"), *[m.metrics.get(k) for k in within],
             *[m.metrics.get(c) for c in cols]] for m in methods]
    return markdown_table(header, rows)


EXTRA = ["position_error_lag1", "rotation_error_deg_lag1", "position_error_std", "rotation_error_deg_std",
         "position_error_p75", "position_error_p90",
         "rotation_error_deg_p75", "rotation_error_deg_p90",
         "euler_distance_deg_mean", "euler_distance_deg_median", "pose_mse",
         "axis_x_error_mean", "axis_y_error_mean", "axis_z_error_mean", "axis_yaw_error_mean"]


def extra_table(methods: list[Method]) -> str:
    keys = [k for k in EXTRA if any(k in m.metrics for m in methods)]
    keys += sorted({k for m in methods for k in m.metrics if k.startswith(("depth_", "azimuth_", "elevation_"))})
    return markdown_table(["method", *keys], [[m.name, *[m.metrics.get(k) for k in keys]] for m in methods])


def method_axis_errors(m: Method) -> dict[str, np.ndarray]:
    p = m.predictions
    return axis_errors(p[io.PRED_POSITION].to_numpy(float), _safe_q(p[io.PRED_QUATERNION].to_numpy(float)),
                       p[io.REF_POSITION].to_numpy(float), p[io.REF_QUATERNION].to_numpy(float))


def _safe_q(q: np.ndarray) -> np.ndarray:
    # A failed image has no quaternion: give it the identity so the axis maths runs; its
    # position is NaN, so its errors stay NaN and it loses every comparison.
    bad = ~np.isfinite(q).all(axis=1)
    q = q.copy()
    q[bad] = [1.0, 0.0, 0.0, 0.0]
    return q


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

    factor: float = 0.5
    min_rotation_deg: float = 2.0
    min_position: float = 0.0
    label_error: dict | None = None  # position_median (data units), rotation_median_deg

    @classmethod
    def of(cls, cfg: Section) -> "ChanceRule":
        return cls(cfg.number("chance_factor", min=0.0, exclusive=True),
                   cfg.number("chance_min_rotation_deg", min=0.0),
                   cfg.number("chance_min_position", min=0.0))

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


def errors_of(m: Method, column: str, images: list[str]) -> np.ndarray:
    """(n_images, n_seeds) per-image errors of ``m`` in the order of ``images`` (capture order)."""
    return np.stack([t.set_index("image").loc[images, column].to_numpy(np.float64) for t in m.runs], axis=1)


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


def _difference_cell(m: Method, other: Method | None, column: str) -> str:
    """``median(m) - median(other) [low, high]`` on the same images, or – without ``other``."""
    if other is None:
        return "–"
    images = other.predictions["image"].tolist()
    c = stats.compare(errors_of(m, column, images), errors_of(other, column, images), "median")
    low, high = c.interval()
    return f"{fmt(c.difference)} [{fmt(low)}, {fmt(high)}]"


def learning_audit(methods: list[Method], rule: ChanceRule) -> tuple[str, dict[str, str]]:
    """Per variant: optimiser steps, training loss first -> last, validation loss, median errors / chance's
    (with intervals), the paired difference to retrieval, and the verdict.

    Returns the markdown table and each variant's status (:meth:`ChanceRule.status`; empty without ``mean``).
    """
    chance = next((m for m in methods if m.name == CHANCE), None)
    if chance is None:
        return "No chance baseline (`mean` in `report.baselines`): learning cannot be judged.", {}
    retrieval = next((m for m in methods if m.name == RETRIEVAL), None)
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
    header = ["variant", "steps", "epochs", "train loss first", "train loss last", "val loss",
              "median pos / chance [95 %]", "median rot / chance [95 %]", f"median pos − {RETRIEVAL} [95 %]",
              f"median rot − {RETRIEVAL} [95 %] (deg)", "verdict"]
    return markdown_table(header, rows), status


def _with_interval(metrics: dict, key: str) -> str:
    """``value [bootstrap low, high]``, then ``; seeds [t low, high]`` where the value is a mean over seeds."""
    text = fmt(metrics.get(key))
    if metrics.get(f"{key}_ci_low") is not None:
        text += f" [{fmt(metrics[f'{key}_ci_low'])}, {fmt(metrics[f'{key}_ci_high'])}]"
    if metrics.get(f"{key}_t_low") is not None:
        text += f"; seeds [{fmt(metrics[f'{key}_t_low'])}, {fmt(metrics[f'{key}_t_high'])}]"
    return text


def seed_count_text(methods: list[Method]) -> str:
    n = max((len(m.seeds) for m in methods), default=1)
    return "one training seed" if n <= 1 else f"{n} training seeds"


def seeds_table(methods: list[Method], keys: list[str]) -> str:
    """Each variant's headline numbers as means over its seeds with 95 % t-intervals over seeds."""
    rows = [[m.name, len(m.seeds), *[f"{fmt(m.metrics.get(k))} [{fmt(m.metrics.get(f'{k}_t_low'))}, "
                                     f"{fmt(m.metrics.get(f'{k}_t_high'))}]" for k in keys]]
            for m in methods if len(m.seeds) > 1]
    return markdown_table(["variant", "seeds", *keys], rows)


def summary_section(methods: list[Method], units: str, rule: ChanceRule, status: dict[str, str],
                    verdicts: dict[str, int], skipped: dict[str, str] | None = None) -> list[str]:
    """The report's first screen: the best variant per headline metric, the baselines for scale, what did not learn."""
    skipped = skipped or {}
    variants = [m for m in methods if m.kind == "variant"]
    lines = []
    rows = []
    for key, label in (("position_error_median", f"median position error ({units})"),
                       ("rotation_error_deg_median", "median rotation error (deg)")):
        finite = [m for m in variants if np.isfinite(m.metrics.get(key, np.inf))]
        best = min(finite, key=lambda m: m.metrics[key], default=None)
        rows.append([label, f"{best.name}: {_with_interval(best.metrics, key)}" if best else None,
                     *["not applicable" if name in skipped else
                       next((_with_interval(b.metrics, key) for b in methods if b.name == name), None)
                       for name in (CHANCE, RETRIEVAL, "localize")]])
    lines.append(markdown_table(["headline", "best variant", "chance (mean)", RETRIEVAL, "localize"], rows))
    lines += [f"- `{name}` is not applicable here: {why}." for name, why in skipped.items()]
    chance = next((m for m in methods if m.name == CHANCE), None)
    for part, key in PART_KEYS.items():
        if chance is not None and key in chance.metrics and not rule.counts(part, chance):
            unit = "deg" if part == "rotation" else units
            lines.append(f"- {part.capitalize()} is not judged on this capture: chance's median "
                         f"({fmt(chance.metrics[key])} {unit}) is at or under the audit's floor "
                         f"({fmt(rule.floor(part))} {unit}): the part barely moves, or no more than the labels' own "
                         "error, so the best variant there compares nothing (Learning audit).")
    if max(len(m.seeds) for m in methods) > 1:
        lines += ["", f"Per variant, the mean over its {seed_count_text(methods)} of the median over the test images; "
                  "in brackets the 95 % interval over those images (a bootstrap widened for the trajectory's "
                  "correlation, seeds averaged in each resample), then the 95 % t-interval over seeds. Baselines have "
                  "one run: their interval over images only."]
    else:
        lines += ["", "Medians over the test images with 95 % intervals over those images (a bootstrap widened for the "
                  "correlation of neighbouring frames; one training seed: set `seeds` in params.yaml for intervals over "
                  "seeds)."]
    if verdicts:
        lines += ["", "The theses' claims on this run: " + ", ".join(
            f"{n} {v}" for v, n in sorted(verdicts.items(), key=lambda kv: -kv[1])) + " (Claims)."]
    lines.append("")
    n = len(variants)
    flagged = [name for name, s in status.items() if s == "not learned"]
    unjudged = [name for name, s in status.items() if s == "not judged"]
    if not any(m.name == CHANCE for m in methods):
        lines.append("Learning not judged: the chance baseline `mean` is not in `report.baselines`.")
    elif flagged:
        lines.append(f"**{len(flagged)} of {n} variants did not learn** (a median error above {rule.factor:g}x "
                     f"the chance baseline's): {', '.join(flagged)}. Their numbers below compare nothing.")
    elif not unjudged:
        lines.append(f"All {n} variants learned: every median error counted is at most {rule.factor:g}x the "
                     "chance baseline's (Learning audit).")
    if unjudged:
        lines.append(f"**Learning not judged for {', '.join(unjudged)}**: no part of the pose they predict is judged "
                     "on this capture (Learning audit).")
    return lines


def claim_context(params: dict, methods: list[Method], capture: dict, status: dict[str, str],
                  rule: ChanceRule) -> Context:
    """What the claims need to know of this run: its setting, the trained methods, who did not learn."""
    cfg = Section.of(params, "report")
    chance = next((m for m in methods if m.name == CHANCE), None)
    reasons = {"not learned": "did not learn (Learning audit)",
               "not judged": "could not be judged on learning (Learning audit)"}
    return Context(
        setting=setting_of(capture), trained={m.name for m in methods if m.kind == "variant"},
        margin=cfg.number("claim_margin", min=0.0, exclusive=True),
        alpha=cfg.number("alpha", min=0.0, max=1.0, exclusive=True),
        not_learned={name: reasons[s] for name, s in status.items() if s in reasons},
        unjudged_parts={part for part in PART_KEYS if chance is not None and not rule.counts(part, chance)})


def _with_azimuth_elevation(methods: list[Method], capture: dict) -> dict[str, list[pd.DataFrame]]:
    """Each method's runs, with the per-image azimuth / elevation loss on a viewing-sphere capture."""
    target = sphere_target(capture)
    if target is None:
        return {m.name: m.runs for m in methods}
    out = {}
    for m in methods:
        out[m.name] = [t.assign(**{AZEL_SQUARED: azimuth_elevation_squared(azimuth_elevation_errors(
            t[io.PRED_POSITION].to_numpy(float), t[io.REF_POSITION].to_numpy(float), target))}) for t in m.runs]
    return out


def _claim_row(i: int, j: Judged, budgets: dict[str, dict], judged: bool) -> list:
    c, claim = j.comparison, j.claim
    low, high = j.interval
    differs = budget_differences(budgets.get(claim.a, {}), budgets.get(claim.b, {}))
    row = [i, f"{claim.name}" + (f" (**budgets differ**: {'; '.join(differs)})" if differs else ""), claim.metric,
           claim.source, budget_text(budgets.get(claim.a, {})), budget_text(budgets.get(claim.b, {})),
           f"{fmt(c.difference)} [{fmt(low)}, {fmt(high)}]", f"±{fmt(j.margin)}",
           f"{fmt(c.trajectory.lag1)}, {fmt(c.trajectory.factor ** 2)}", j.test.p]
    mde = j.mde()
    power = f"{fmt(mde)} ({fmt(100 * mde / abs(j.stat_b))} % of b)" if j.stat_b else fmt(mde)
    if judged:
        return [*row, j.p_adjusted, power, f"**{j.verdict}**"]
    return [*row, power, j.reason]


def claims_table(params: dict, methods: list[Method], capture: dict, ctx: Context) -> tuple[str, dict[str, int]]:
    """``report.claims`` on this run (:func:`posereg.claims.judge`): the judged family with raw and Holm p and
    verdicts, the descriptive ones (one training seed), those not judged and those outside their setting.

    Returns the markdown and the count of each verdict (and of each status that is not a verdict).
    """
    entries = read_claims(Section.of(params, "report").get("claims"))
    present = {m.name for m in methods}
    run = [e for e in entries if isinstance(e, dict) and {e.get("a"), e.get("b")} <= present]
    skipped = [e for e in entries if e not in run]
    results = judge(parse_claims(run, present), _with_azimuth_elevation(methods, capture), ctx)
    budgets = {m.name: m.budget for m in methods}
    numbered = list(enumerate(results, start=1))
    head = ["#", "claim", "metric", "source", "budget a", "budget b", "a − b [95 %]", "margin",
            "lag 1, frames per independent image", "p"]
    parts = []
    judged = [(i, j) for i, j in numbered if j.status == "judged"]
    if judged:
        parts += [f"**Judged** ({len(judged)} claims, one family: Holm-adjusted p, verdicts at alpha "
                  f"{fmt(ctx.alpha)}):", "",
                  markdown_table([*head, "p (Holm)", "detectable (80 % power)", "verdict"],
                                 [_claim_row(i, j, budgets, True) for i, j in judged]), ""]
        weak = [(i, j) for i, j in judged if j.verdict == "inconclusive"]
        if weak:
            parts += ["Inconclusive, and what would help: " + "; ".join(
                f"#{i} detects {fmt(j.mde())} ({fmt(100 * j.mde() / abs(j.stat_b))} % of b); "
                + ("training seeds are most of its error: more seeds would help" if j.seed_share > 0.5 else
                   "the test images are most of its error: more seeds alone would help little")
                for i, j in weak) + ".", ""]
    described = [(i, j) for i, j in numbered if j.status == "descriptive"]
    if described:
        parts += [f"**Descriptive only** ({len(described)} claims): a trained method has one training seed, so "
                  f"its training variation is unmeasured and no verdict is given; with {MIN_SEEDS} or more seeds "
                  "(`seeds: [0, 1, 2]`) every claim here would be judged. The interval counts the test images only.", "",
                  markdown_table([*head, "detectable (images only)", "why no verdict"],
                                 [_claim_row(i, j, budgets, False) for i, j in described]), ""]
    unjudged = [(i, j) for i, j in numbered if j.status == "not judged"]
    if unjudged:
        parts += ["**Not judged**:", "", *[f"- #{i} {j.claim.name} ({j.claim.metric}, {j.claim.source}): {j.reason}."
                                             for i, j in unjudged], ""]
    outside = [(i, j) for i, j in numbered if j.status == "outside setting"]
    if outside:
        rows = [[i, j.claim.name, j.claim.metric, j.claim.source, " / ".join(j.claim.settings),
                 f"{fmt(j.comparison.difference)} [{fmt(j.interval[0])}, {fmt(j.interval[1])}]"
                 if j.comparison else "–"] for i, j in outside]
        parts += [f"**Outside the thesis's setting** ({len(outside)} claims, made on other captures than this "
                  f"run's {ctx.setting}): shown for reference, never judged.", "",
                  markdown_table(["#", "claim", "metric", "source", "made on", "a − b [95 %, images only]"], rows), ""]
    if skipped:
        names = ", ".join(f"{e.get('a')} vs {e.get('b')}" if isinstance(e, dict) else repr(e) for e in skipped)
        parts += [f"Skipped (a method is not in this run): {names}.", ""]
    return ("\n".join(parts) if parts else "No claims in `report.claims`."), verdict_counts(results)


def published_section(methods: list[Method], capture: dict, within: list[str],
                      tables: list[tuple[str, str]] | None = None) -> str:
    """Each result table of the seeds (``published.yaml``), or only ``tables`` ((thesis file, table) pairs:
    a protocol's own), with this run's numbers beside its rows.

    A row whose ``variant`` is in this run gets our median errors and our % within figures (this run's
    thresholds, in this run's units, not the seed's); the seed's data and ours are named side by side.
    """
    ours = {m.name: m for m in methods}
    units = capture["units"]
    parts = [f"Ours: the simulated `{capture['source']}` capture of this run ({capture['frames']} frames, {units}), "
             f"{seed_count_text(methods)}, sized for a CPU. Theirs: the real captures named under each table. The numbers "
             "are set side by side to compare orderings, not values.", ""]
    for table in load_published():
        if tables is not None and (table["seed"], table["table"]) not in tables:
            continue
        keys = ["position_error_median", "rotation_error_deg_median", *within]
        own = [f"our median pos ({units})", "our median rot (deg)", *[f"our % {k}" for k in within]]
        if any(c.startswith("MSE loss (azimuth") for c in table["columns"]):  # seed 002's small-NORB tables
            keys.append(AZEL_MSE)
            own.append("our MSE (azimuth, elevation) (deg²)")
        rows = []
        for row in table["rows"]:
            m = ours.get(row["variant"]) if row["variant"] else None
            mine = [m.metrics.get(k) for k in keys] if m else [None] * len(own)
            rows.append([row["label"], row["variant"] or "–", *row["values"], *mine])
        with_ours = any(r["variant"] in ours for r in table["rows"])
        parts += [f"**Seed {table['seed'][:3]}, {table['table']}**: {table['caption']}. Their data: {table['data']}", "",
                  markdown_table(["row", "posereg variant", *table["columns"], *(own if with_ours else [])],
                                 [r if with_ours else r[: 2 + len(table["columns"])] for r in rows]), ""]
    return "\n".join(parts)


def head_to_head_tables(methods: list[Method]) -> str:
    errors = {m.name: method_axis_errors(m) for m in methods}
    for m in methods:  # failures lose on every axis
        fail = ~np.isfinite(m.predictions[io.PRED_POSITION].to_numpy(float)).all(axis=1)
        for a in AXES:
            errors[m.name][a] = np.where(fail, np.inf, errors[m.name][a])
    names = [m.name for m in methods]
    parts = []
    for axis in AXES:
        rows = [[a, *[None if a == b else head_to_head(errors[a], errors[b])[axis] for b in names]] for a in names]
        parts += [f"**{axis}**: % of test images where the row method is closer to the reference than the column method.",
                  "", markdown_table(["row beats column", *names], rows), ""]
    return "\n".join(parts)


def lineage(root: Path, params: dict, methods: list[Method]) -> str:
    lines = []
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, timeout=10)
        sha = commit.stdout.strip() or "unknown"
        lines.append(f"- git commit: `{sha}`" + (" (with uncommitted changes)" if dirty.stdout.strip() else ""))
    except (OSError, subprocess.SubprocessError):
        lines.append("- git commit: unknown (git not available)")
    lock_path = root / "dvc.lock"
    if lock_path.exists():
        lock = yaml.safe_load(lock_path.read_text()) or {}
        lines += ["", "Inputs of every stage of this run's DAG, from `dvc.lock` (md5 of each dependency):", ""]
        rows = []
        current = dag_stages(root, params) if (root / "dvc.yaml").exists() else {}
        for stage, entry in sorted((lock.get("stages") or {}).items()):
            if current and stage not in current:  # a variant or seed removed from params since: not this run
                continue
            rows += [[stage, f"`{dep['path']}`", f"`{dep.get('md5', '')}`"] for dep in entry.get("deps", [])]
        lines.append(markdown_table(["stage", "input", "md5"], rows))
        lines += ["", "Settings behind each method's numbers (a variant's resolved settings, "
                  "`data/variants/<variant>.json`, which its train stages depend on; a baseline's params in "
                  "`dvc.lock`):", ""]
        stages = lock.get("stages") or {}
        for m in methods:
            resolved = root / "data" / "variants" / f"{m.name}.json"
            settings = io.read_json(resolved) if m.kind == "variant" and resolved.exists() else (
                (stages.get(m.name) or {}).get("params"))
            if settings:
                flat = yaml.safe_dump(settings, sort_keys=True, default_flow_style=True, width=10**6).strip()
                lines.append(f"- **{m.name}**: `{flat}`")
    else:
        lines.append("- dvc.lock: not yet written (run through `dvc repro` for the full lineage)")
    if (root / "dvc.yaml").exists():
        lines += ["", "The pipeline (`dvc dag`):", "", "```mermaid", mermaid_dag(root, params), "```"]
    return "\n".join(lines)


def _matrix_axis(value, params: dict) -> list:
    """A matrix axis of dvc.yaml: a list, or ``${key}`` naming a params list (its items) or mapping (its keys)."""
    ref = re.fullmatch(r"\$\{(\w+)\}", value) if isinstance(value, str) else None
    return list(params.get(ref.group(1), [])) if ref else list(value)


def dag_stages(root: Path, params: dict) -> dict[str, tuple[list[str], list[str]]]:
    """Every stage of dvc.yaml under these params, matrix stages expanded: name -> (deps, outs)."""
    spec = yaml.safe_load((root / "dvc.yaml").read_text())
    stages = {}
    for name, st in spec["stages"].items():
        if "matrix" not in st:
            stages[name] = (st.get("deps", []), [_path(o) for k in ("outs", "metrics", "plots") for o in st.get(k, [])])
            continue
        axes = {k: _matrix_axis(v, params) for k, v in st["matrix"].items()}
        for combo in itertools.product(*axes.values()):
            item = dict(zip(axes, combo))
            sub = lambda v: re.sub(r"\$\{item\.(\w+)\}", lambda m: str(item[m.group(1)]), v)  # noqa: E731
            stages[f"{name}@" + "-".join(map(str, combo))] = (
                [sub(d) for d in st.get("deps", [])],
                [sub(_path(o)) for k in ("outs", "metrics", "plots") for o in st.get(k, [])])
    return stages


def mermaid_dag(root: Path, params: dict) -> str:
    """The stage graph of dvc.yaml as a Mermaid flowchart, matrix stages expanded (as `dvc dag --mermaid`)."""
    stages = dag_stages(root, params)
    ids = {name: f"s{i}" for i, name in enumerate(stages)}
    lines = ["flowchart TD"] + [f'  {ids[n]}["{n}"]' for n in stages]
    for b, (deps, _) in stages.items():
        for a, (_, outs) in stages.items():
            if a != b and any(d == o or d.startswith(o + "/") or o.startswith(d + "/") for d in deps for o in outs):
                lines.append(f"  {ids[a]} --> {ids[b]}")
    return "\n".join(dict.fromkeys(lines))


def _path(entry) -> str:
    return next(iter(entry)) if isinstance(entry, dict) else entry


def to_html(markdown: str, fig_dir: Path) -> str:
    """A self-contained HTML page of the report's markdown subset, figures embedded as data URIs."""
    out, table, code = [], [], None
    for line in markdown.split("\n"):
        if code is not None:
            if line.startswith("```"):
                cls = ' class="mermaid"' if code[0] == "mermaid" else ""
                out.append(f"<pre{cls}>" + html.escape("\n".join(code[1:])) + "</pre>")
                code = None
            else:
                code.append(line)
            continue
        if line.startswith("```"):
            code = [line[3:].strip()]
            continue
        if line.startswith("|"):
            table.append(line)
            continue
        if table:
            out.append(_html_table(table))
            table = []
        if m := re.match(r"(#+) (.*)", line):
            level = len(m.group(1))
            out.append(f"<h{level}>{_inline(m.group(2))}</h{level}>")
        elif m := re.match(r"!\[(.*)\]\((.*)\)", line):
            data = base64.b64encode((fig_dir / Path(m.group(2)).name).read_bytes()).decode()
            out.append(f'<figure><img alt="{html.escape(m.group(1))}" src="data:image/png;base64,{data}">'
                       f"<figcaption>{html.escape(m.group(1))}</figcaption></figure>")
        elif line.startswith("- "):
            out.append(f"<li>{_inline(line[2:])}</li>")
        elif line.strip():
            out.append(f"<p>{_inline(line)}</p>")
    if table:
        out.append(_html_table(table))
    style = ("body{font-family:sans-serif;max-width:1100px;margin:auto;padding:1em}"
             "table{border-collapse:collapse;margin:1em 0;font-size:90%}td,th{border:1px solid #bbb;padding:2px 6px}"
             "img{max-width:100%}pre{background:#f4f4f4;padding:.5em;overflow:auto}")
    return ("<!DOCTYPE html><html><head><meta charset=\"utf-8\"><title>posereg report</title>"
            f"<style>{style}</style></head><body>\n" + "\n".join(out) + "\n</body></html>\n")


def _inline(text: str) -> str:
    text = html.escape(text)
    text = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", text)
    return re.sub(r"`(.+?)`", r"<code>\1</code>", text)


def _html_table(lines: list[str]) -> str:
    rows = [[c.strip() for c in line.strip().strip("|").split("|")] for line in lines if not re.match(r"\|(-+\|)+$", line)]
    head = "".join(f"<th>{_inline(c)}</th>" for c in rows[0])
    body = "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>" for r in rows[1:])
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def build_report(root: Path, params: dict, capture: dict, sfm: dict, split: dict, methods: list[Method],
                 figures: list[tuple[str, str]], skipped: dict[str, str] | None = None,
                 protocol: dict | None = None) -> str:
    """The report's markdown; ``skipped`` names the baselines that do not apply (:func:`not_applicable`).
    A thesis protocol's run passes ``protocol``: ``section``, its Protocol section (protocols.report_section),
    and ``tables``, the (thesis file, table) pairs its Published section shows."""
    units = capture["units"]
    # the threshold columns in the order params.yaml lists them
    evaluate = Section.of(params, "evaluate")
    angle_error = read_angle_error(evaluate)
    within = shown_within(read_thresholds(evaluate, units, split.get("extent")), angle_error)
    rule = replace(ChanceRule.of(Section.of(params, "report")), label_error=sfm.get("label_error"))
    audit, status = learning_audit(methods, rule)
    ctx = claim_context(params, methods, capture, status, rule)
    claims, verdicts = claims_table(params, methods, capture, ctx)
    summary = summary_section(methods, units, rule, status, verdicts, skipped)
    lines = ["# posereg report", "", "## Summary", "", *summary, "", *(protocol["section"] if protocol else []),
             "## Learning audit", "",
             "Per variant: optimiser steps, the training loss of the first and last epoch, the best validation "
             f"loss (where a validation slice is carved), and the median errors over the chance baseline's "
             f"(`mean`: the training split's mean pose for every test image). A ratio above {rule.factor:g} "
             "flags the variant; a part chance cannot be beaten on "
             f"(chance median rotation under {fmt(rule.floor('rotation'))} deg, position under "
             f"{fmt(rule.floor('position'))} {units}) does not count (its ratio is shown in parentheses)"
             + (f": {rule.factor:g}x chance would have to beat the labels' own error against the truth"
                if rule.label_error else "") + ".", "", audit, "", "## Dataset", ""]
    lines.append(markdown_table(
        ["source", "frames", "image size", "units", "labels", "train", "test", "split", f"extent ({units})",
         f"test to nearest train, median ({units})", "test to nearest train, median (deg)"],
        [[capture["source"], capture["frames"], f"{capture['width']}x{capture['height']}", units,
          sfm["source"], split["train"], split["test"], split["strategy"], split.get("extent"),
          split.get("nearest_train_position_median"), split.get("nearest_train_rotation_deg_median")]],
    ))
    lines += ["", "Extent: the diagonal of the box around every frame's position. Nearest train: per test frame the "
              "distance to the closest training position and the angle to the closest training rotation; what a "
              "split lets a method interpolate from (a random split of a continuous sweep puts a training frame "
              "beside nearly every test frame; `split.strategy: blocks` keeps runs of frames apart)."]
    constant = split.get("constant_position_axes") or []
    if constant:
        what = "the position does not vary (a rotation-only sweep)" if len(constant) == 3 else \
            f"the position does not vary along {', '.join(constant)} beyond a noise-level spread " \
            "(`standardize.min_relative_spread`, `min_spread_over_noise`), which the networks do not regress"
        lines += ["", f"In this capture {what}: positions are centred, not scaled, and a position error "
                  "is not judged against chance where chance cannot be beaten (Learning audit)."]
    if split.get("excluded_unregistered"):
        lines += ["", f"Excluded from the split (not registered by SfM): {', '.join(split['excluded_unregistered'])}"]
    lines += ["", "## Labels", ""]
    if sfm["source"] == "sfm":
        rows = [["registered", f"{sfm['registered']} / {sfm['total']}"],
                ["unregistered images", ", ".join(sfm["unregistered"]) or "none"],
                ["3-D points", sfm["points"]],
                ["mean reprojection error (px)", sfm["mean_reprojection_error"]]]
        err = sfm.get("label_error")
        if err:
            rows += [[f"position RMSE vs ground truth ({units})", err["position_rmse"]],
                     [f"median position error ({units})", err["position_median"]],
                     ["median rotation error (deg)", err["rotation_median_deg"]],
                     ["max rotation error (deg)", err["rotation_max_deg"]]]
        lines.append(markdown_table(["SfM label quality", "value"], rows))
    else:
        lines.append(f"Labels are the capture's own poses, from {sfm.get('origin') or 'the data set'} "
                     f"({sfm['registered']} of {sfm['total']} frames with a pose), not from SfM.")
        err = sfm.get("label_error")
        if err:
            lines[-1] += (f" They are off the true poses by a median {fmt(err['position_median'])} {units} and "
                          f"{fmt(err['rotation_median_deg'])} deg (the tracker's noise).")
    lines += ["", "## Results", "",
              f"Errors on the test split in {units} and degrees (geodesic rotation error `2·acos(|⟨q̂,q⟩|)`). "
              "`% within_*` columns: share of test images inside both bounds; a failed image counts as outside; "
              + ("angle bounds on the geodesic error." if angle_error == "geodesic" else
                 "angle bounds on seed 000's Euler-angle distance (`_euler`; `evaluate.angle_error`), "
                 "the geodesic ones beside them in metrics.json."), "",
              threshold_table(methods, units, within), "", *_across_seeds_part(methods, units, within),
              "Further metrics: the lag-1 autocorrelation of each error along the test sequence (`_lag1`, Claims), "
              "percentiles, seed 000's Euler-angle distance (not a rotation metric; beside the "
              "geodesic error, never instead of it), seed 002's pose MSE, mean error per axis "
              f"({units}; yaw in degrees).", "", extra_table(methods), "",
              "## Claims", "",
              "Each claim of the three theses (`report.claims`; README \"Claims\") compares methods a and b on the "
              "same test images. The estimand is the difference of the metric, a − b (each side's statistic the mean "
              "over its training seeds; negative: a has the lower error). Its standard error counts the test images "
              "(a paired bootstrap, widened by the trajectory's factor: test frames in capture order are correlated, "
              "so an image counts as 1 / (frames per independent image)) and, with several seeds, the training "
              "seeds; the 95 % interval and p are both from it. Kinds: *better than* (two-sided test of 0), "
              "*ties with* (inside ± margin, TOST), *no worse than* (not worse by more than the margin, one-sided); "
              f"the margin is {fmt(100 * ctx.margin)} % of b's statistic unless the claim sets its own. The verdicts "
              f"of one run are one family, Holm-adjusted at alpha {fmt(ctx.alpha)}: **supported**, **reversed** (b "
              "better), **not supported** (a tie where a difference was claimed, or a difference where a tie was; "
              "at Bonferroni's alpha / m), else **inconclusive**; *detectable* is the smallest difference the run "
              "finds with 80 % power at alpha / m. "
              "Our data are simulated, not the theses' captures: a verdict says what holds here.", "", claims, "",
              "## Published numbers beside ours", "",
              published_section(methods, capture, within, protocol["tables"] if protocol else None),
              "## Head to head", "", head_to_head_tables(methods), "## Figures", ""]
    lines += [f"![{caption}]({path})\n" for caption, path in figures]
    lines += ["## Lineage", "", lineage(root, params, methods)]
    return "\n".join(lines) + "\n"


def _across_seeds_part(methods: list[Method], units: str, within: list[str]) -> list[str]:
    if max(len(m.seeds) for m in methods) < 2:
        return []
    keys = ["position_error_median", "rotation_error_deg_median", *within]
    return [f"Each variant's numbers above are means over its {seed_count_text(methods)}. Across seeds: the mean "
            "with its 95 % Student t interval over seeds (training variation, where the bootstrap intervals give "
            f"the test images' variation); positions in {units}.", "", seeds_table(methods, keys), ""]


def write_metrics_json(methods: list[Method], keys: list[str], path: Path) -> None:
    """reports/metrics.json, a DVC metrics file: per method its headline numbers (``keys``) with their
    bootstrap and (several seeds) t intervals, so that ``dvc exp show`` lists them per experiment."""
    suffixes = ("", "_ci_low", "_ci_high", "_t_low", "_t_high")
    out = {m.name: {"seeds": len(m.seeds) or 1, **{k + x: m.metrics[k + x] for k in keys for x in suffixes
                                                    if k + x in m.metrics}} for m in methods}
    io.write_json(out, path)


def write_metrics_csv(methods: list[Method], path: Path) -> None:
    """One row per method, every metric a column: reports/metrics.csv."""
    rows = [{"method": m.name, "kind": m.kind, **{k: v for k, v in m.metrics.items() if not isinstance(v, (dict, list))}}
            for m in methods]
    io.write_table(pd.DataFrame(rows), path)


def depth_examples(methods: list[Method], frames_dir: Path) -> list[tuple]:
    """(title, input image, ground-truth depth, predicted depth) for each saved depth prediction."""
    rows = []
    for m in methods:
        for png in sorted((m.folder / "depth").glob("*.png")) if m.folder else []:
            pred = io.read_depth(png)
            ref = cv2.resize(io.read_depth(frames_dir / "depth" / png.name), pred.shape[::-1], interpolation=cv2.INTER_NEAREST)
            img = load_images(frames_dir / "frames", [png.name], pred.shape[0])[0].permute(1, 2, 0).numpy()
            rows.append((f"{m.name}: {png.name}", img.squeeze(), ref, pred))
    return rows
