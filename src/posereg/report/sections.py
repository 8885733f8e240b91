"""The report's markdown, section by section: Summary, (Protocol,) Learning audit, Dataset, Labels, Results,
Claims, Published numbers beside ours, Head to head, Figures, Lineage."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from posereg import io
from posereg.baselines import BASELINES
from posereg.chance import CHANCE
from posereg.claims import (AZEL_SQUARED, FAR_FACTORS, FAR_SEEDS, METRICS, MIN_SEEDS, PLAN_FACTORS, PLAN_SEEDS,
                            Context, Judged, judge, parse_claims, read_claims, setting_of, verdict_counts)
from posereg.metrics import AZEL_MSE, azimuth_elevation_errors, azimuth_elevation_squared, shown_within, sphere_target
from posereg.published import load_published
from posereg.report.audit import PART_KEYS, RETRIEVAL, ChanceRule, find, learning_audit
from posereg.report.conclusion import Headline, best_variant, conclusion, headline
from posereg.report.lineage import lineage
from posereg.report.load import Method, Run
from posereg.report.tables import (budget_differences, budget_text, extra_table, head_to_head_tables, seed_count_text,
                                   seeds_table, thesis_title, threshold_table, with_interval, THESES)
from posereg.settings import Evaluate, Report
from posereg.text import contents, fmt, markdown_table


def summary_columns(baselines: list[str]) -> list[str]:
    """The baselines the Summary sets beside the best variant, for scale: chance first, retrieval (the audit's
    reference) next, then the others in ``report.baselines``'s order."""
    return sorted(baselines, key=lambda name: (name != CHANCE, name != RETRIEVAL))


def _headline_table(methods: list[Method], units: str, baselines: list[str], skipped: dict[str, str],
                    lead: Headline | None) -> str:
    """The headline variant (``lead``, where there is one), the lowest of the variants per metric (picked after
    the fact), then the baselines."""
    variants = [m for m in methods if m.kind == "variant"]
    rows = []
    for key, label in (("position_error_median", f"median position error ({units})"),
                       ("rotation_error_deg_median", "median rotation error (deg)")):
        best = best_variant(variants, key)
        rows.append([label, *([f"{lead.method.name}: {with_interval(lead.method.metrics, key)}"] if lead else []),
                     f"{best.name}: {fmt(best.metrics[key])}" if best else None,
                     *["not applicable" if name in skipped else
                       next((with_interval(b.metrics, key) for b in methods if b.name == name), None)
                       for name in baselines]])
    header = [BASELINES.entry(name, "report.baselines").label for name in baselines]
    lead_header = [f"headline variant ({'fixed in advance' if lead.chosen == 'in advance' else 'picked after the fact'})"
                   ] if lead else []
    return markdown_table(["headline", *lead_header, f"lowest of {len(variants)} variants (picked after the fact)",
                           *header], rows)


def summary_section(methods: list[Method], units: str, rule: ChanceRule, baselines: list[str],
                    skipped: dict[str, str] | None = None, lead: Headline | None = None) -> list[str]:
    """The headline numbers: the headline variant (``lead``), the best variant per metric, the baselines for
    scale (``baselines``: ``report.baselines``), the parts of the pose not judged on this capture."""
    skipped = skipped or {}
    lines = [_headline_table(methods, units, summary_columns(baselines), skipped, lead)]
    lines += [f"- `{name}` is not applicable here: {why}." for name, why in skipped.items()]
    chance = find(methods, CHANCE)
    for part, key in PART_KEYS.items():
        if chance is not None and key in chance.metrics and not rule.counts(part, chance):
            unit = "deg" if part == "rotation" else units
            lines.append(f"- {part.capitalize()} is not judged on this capture: chance's median "
                         f"({fmt(chance.metrics[key])} {unit}) is at or under the audit's floor "
                         f"({fmt(rule.floor(part))} {unit}): the part barely moves, or no more than the labels' own "
                         "error, so the best variant there compares nothing (Learning audit).")
    if max(len(m.seeds) for m in methods) > 1:
        lines += ["", f"Per variant, the mean over its {seed_count_text(methods)} of the median over the test images; "
                  "in brackets the 95 % interval over those images (the sign test's order statistics at the effective "
                  "number of images, neighbouring frames being correlated), then the 95 % t-interval over seeds. "
                  "Baselines have one run: their interval over images only."]
    else:
        lines += ["", "Medians over the test images with 95 % intervals over those images (the sign test's order "
                  "statistics at the effective number of images, neighbouring frames being correlated; one training "
                  "seed: set `seeds` in params.yaml for intervals over seeds)."]
    return lines  # what learned and the claims' verdicts: the Conclusion says it


def claim_context(r: Report, methods: list[Method], capture: dict, status: dict[str, str],
                  rule: ChanceRule) -> Context:
    """What the claims need to know of this run (``r``: its ``report`` settings): its setting, the trained
    methods, who did not learn."""
    chance = find(methods, CHANCE)
    return Context(
        setting=setting_of(capture), trained={m.name for m in methods if m.kind == "variant"},
        units=capture["units"], alpha=r.alpha,
        not_learned={name: "could not be judged on learning (Learning audit)"
                     for name, s in status.items() if s == "not judged"},
        at_chance={name for name, s in status.items() if s == "not learned"},
        unjudged_parts={part for part in PART_KEYS if chance is not None and not rule.counts(part, chance)},
        source=capture["source"])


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
    notes = [f"**{j.note}**"] if j.note else []
    notes += [f"**budgets differ**: {'; '.join(differs)}"] if differs else []
    row = [i, f"{claim.name}" + (f" ({'; '.join(notes)})" if notes else ""), claim.metric,
           claim.source, budget_text(budgets.get(claim.a, {})), budget_text(budgets.get(claim.b, {})),
           f"{fmt(c.difference)} [{fmt(low)}, {fmt(high)}] ({_level_text(j)})", _margin_text(j),
           f"{fmt(c.trajectory.lag1)}, {fmt(c.trajectory.factor ** 2)}", j.test.p]
    mde = j.mde()
    power = f"{fmt(mde)} ({fmt(100 * mde / abs(j.stat_b))} % of b)" if j.stat_b else fmt(mde)
    if judged:
        return [*row, j.p_adjusted, power, f"**{j.verdict}**"]
    return [*row[:-1], power]  # no verdict: no p either (a p of the images alone would read as one)


def _level_text(j: Judged) -> str:
    """The interval's level and what reads it: 90 % for a one-sided test (TOST, no worse) at alpha 0.05."""
    one_sided = j.claim.kind in ("tie", "no_worse")
    return f"{fmt(100 * j.level)} %" + (", one-sided test" if one_sided else "")


def _margin_text(j: Judged) -> str:
    """``±2 pp`` in the statistic's units (a length in the run's), or – where a better claim sets none."""
    if not j.margin:
        return "–"
    unit = {"pp": " pp", "deg": " deg", "deg2": " deg²"}.get(METRICS[j.claim.metric].unit, "")
    return f"±{fmt(j.margin)}{unit}"


CLAIM_HEADER = ["#", "claim", "metric", "source", "budget a", "budget b", "a − b [interval]", "margin",
                "lag 1, frames per independent image", "p"]


def _judged_part(numbered: list[tuple[int, Judged]], budgets: dict[str, dict], ctx: Context) -> list[str]:
    judged = [(i, j) for i, j in numbered if j.status == "judged"]
    if not judged:
        return []
    parts = [f"**Judged** ({len(judged)} claims, one family: Holm-adjusted p, verdicts at alpha {fmt(ctx.alpha)}):", "",
             markdown_table([*CLAIM_HEADER, "p (Holm)", "detectable (80 % power)", "verdict"],
                            [_claim_row(i, j, budgets, True) for i, j in judged]), ""]
    weak = [(i, j) for i, j in judged if j.verdict == "inconclusive"]
    if weak:
        parts += ["**Inconclusive, and what would decide it** (the seeds and the capture length at which the "
                  "detectable difference falls under the target: the margin, or for a *better* claim the difference "
                  "this run measured where that is larger; from this run's parts of the error; the time is this run's "
                  f"training time per seed of both methods, scaled). {LONGER.get(ctx.source, LONGER[''])}", "",
                  *[f"- #{i} detects {fmt(j.mde())}, its target {fmt(j.plan_target)}; "
                    + ("training seeds are most of its error" if j.seed_share > 0.5 else "the test images are most of its error")
                    + f": {_plan_text(j, budgets)}." for i, j in weak], ""]
    return parts


# What "an f x longer capture" of the plans is for each source: more independent test images, not denser frames.
LONGER = {
    "synthetic_ultrasound": "A longer capture here is `capture.ultrasound.frames` and `capture.ultrasound.passes` "
                            "both times f at the same `train.epochs`: new poses, where more frames alone are "
                            "denser frames of one path.",
    "synthetic_room": "This source renders at most one loop of the room (more frames are denser views of it): a "
                      "longer capture means a second recording, which it cannot render.",
    "synthetic_turntable": "This source's views are its whole grid (more lightings are the same poses): a longer "
                           "capture means more objects, which it cannot render.",
    "": "A longer capture means a longer recording of new poses; more frames of the same path are not one.",
}


def _longer(factor: int) -> str:
    """``a 4x longer capture``, ``an 8x longer capture``."""
    return f"{'an' if str(factor)[0] == '8' else 'a'} {factor}x longer capture"


def _plan_text(j: Judged, budgets: dict[str, dict]) -> str:
    """``6 seeds (about 12 min more training here), or 3 seeds x a 4x longer capture (…)``; where none within
    the plans' bounds decides it, the design beyond them with the least training (:meth:`Judged.cheapest_plan`),
    or that none up to those far bounds does."""
    per_seed = sum(budgets.get(m, {}).get("seconds") or 0.0 for m in (j.claim.a, j.claim.b))
    k = max(j.comparison.seeds)

    def text(seeds: int, factor: int) -> str:
        minutes = (seeds * factor - k) * per_seed / 60.0
        cost = f"{fmt(minutes)} min" if minutes < 120 else f"{fmt(minutes / 60.0)} h"
        return (f"{seeds} seeds" + (f" x {_longer(factor)}" if factor > 1 else "")
                + (f" (about {cost} more training here)" if per_seed else ""))

    plans = j.plans()
    if plans:
        return ", or ".join(text(*design) for design in plans[:2])
    far = j.cheapest_plan()
    if far:
        return f"nothing up to {PLAN_SEEDS} seeds and {_longer(PLAN_FACTORS[-1])}; beyond them, {text(*far)}"
    return (f"no design up to {FAR_SEEDS} seeds and {_longer(FAR_FACTORS[-1])} brings the detectable "
            "difference under the target")


def _unjudged_parts(numbered: list[tuple[int, Judged]], budgets: dict[str, dict], ctx: Context) -> list[str]:
    """The claims without a verdict: descriptive (one training seed), not judged, outside their setting."""
    parts = []
    described = [(i, j) for i, j in numbered if j.status == "descriptive"]
    if described:
        one_seed = sorted({m for _, j in described for m in (j.claim.a, j.claim.b) if m in ctx.trained})
        parts += [f"**Descriptive only** ({len(described)} claims): no verdict, because "
                  f"{', '.join(one_seed) if len(one_seed) <= 4 else 'every trained method'} "
                  f"{'has' if len(one_seed) == 1 else 'have'} one training seed, so training variation is unmeasured; "
                  f"with {MIN_SEEDS} or more seeds (`seeds: [0, 1, 2]`) every claim here would be judged. The interval "
                  "counts the test images only, and no p is given.", "",
                  markdown_table([*CLAIM_HEADER[:-1], "detectable (images only)"],
                                 [_claim_row(i, j, budgets, False) for i, j in described]), ""]
    unjudged = [(i, j) for i, j in numbered if j.status == "not judged"]
    if unjudged:
        parts += ["**Not judged**:", "", *[f"- #{i} {j.claim.name} ({j.claim.metric}, {j.claim.source}): {j.reason}."
                                             for i, j in unjudged], ""]
    outside = [(i, j) for i, j in numbered if j.status == "outside setting"]
    if outside:
        rows = [[i, j.claim.name, j.claim.metric, j.claim.source, " / ".join(j.claim.settings),
                 f"{fmt(j.comparison.difference)} [{fmt(j.interval[0])}, {fmt(j.interval[1])}] ({_level_text(j)})"
                 if j.comparison else "–"] for i, j in outside]
        parts += [f"**Outside the thesis's setting** ({len(outside)} claims, made on other captures than this "
                  f"run's {ctx.setting}): shown for reference, never judged.", "",
                  markdown_table(["#", "claim", "metric", "source", "made on", "a − b [interval, images only]"], rows), ""]
    return parts


def judge_run(claims, methods: list[Method], capture: dict, ctx: Context) -> tuple[list[Judged], list]:
    """``claims`` (``report.claims``) on this run (:func:`posereg.claims.judge`), in the Claims table's order (its
    ``#`` is the position plus one), and the entries left out because a method is not in the run."""
    entries = read_claims(claims)
    present = {m.name for m in methods}
    run = [e for e in entries if isinstance(e, dict) and {e.get("a"), e.get("b")} <= present]
    skipped = [e for e in entries if e not in run]
    return judge(parse_claims(run, present), _with_azimuth_elevation(methods, capture), ctx), skipped


def claims_markdown(results: list[Judged], skipped: list, methods: list[Method], ctx: Context) -> str:
    """The judged family with raw and Holm p and verdicts, the descriptive ones (one training seed), those not
    judged and those outside their setting, and those skipped."""
    budgets = {m.name: m.budget for m in methods}
    numbered = list(enumerate(results, start=1))
    parts = [*_judged_part(numbered, budgets, ctx), *_unjudged_parts(numbered, budgets, ctx)]
    if skipped:
        names = ", ".join(f"{e.get('a')} vs {e.get('b')}" if isinstance(e, dict) else repr(e) for e in skipped)
        parts += [f"Skipped (a method is not in this run): {names}.", ""]
    return "\n".join(parts) if parts else "No claims in `report.claims`."


def claims_table(claims, methods: list[Method], capture: dict, ctx: Context) -> tuple[str, dict[str, int]]:
    """:func:`claims_markdown` of :func:`judge_run`, and the count of each verdict (and of each status that is
    not a verdict)."""
    results, skipped = judge_run(claims, methods, capture, ctx)
    return claims_markdown(results, skipped, methods, ctx), verdict_counts(results)


def published_section(methods: list[Method], capture: dict, within: list[str],
                      tables: list[tuple[str, str]] | None = None, status: dict[str, str] | None = None) -> str:
    """Each result table of the theses (``published.yaml``), or only ``tables`` ((thesis file, table) pairs:
    a protocol's own), with this run's numbers beside its rows.

    A row whose ``variant`` is in this run gets our median errors and our % within figures (this run's
    thresholds, in this run's units, not the thesis's); the thesis's data and ours are named side by side.
    A variant the learning audit (``status``) found not learned says so beside its name, and a table with
    ours ends on chance's own row (the `mean` baseline) by the same measures: a row that stays at chance
    under the thesis's own setting is read beside both.
    """
    ours = {m.name: m for m in methods}
    units = capture["units"]
    parts = [f"Ours: the simulated `{capture['source']}` capture of this run ({capture['frames']} frames, {units}), "
             f"{seed_count_text(methods)}, sized for a CPU. Theirs: the real captures named under each table. The numbers "
             "are set side by side to compare orderings, not values.", ""]
    for table in load_published():
        if tables is not None and (table["thesis"], table["table"]) not in tables:
            continue
        keys = ["position_error_median", "rotation_error_deg_median", *within]
        own = [f"our median pos ({units})", "our median rot (deg)", *[f"our % {k}" for k in within]]
        if any(c.startswith("MSE loss (azimuth") for c in table["columns"]):  # the PoseCap thesis's small-NORB tables
            keys.append(AZEL_MSE)
            own.append("our MSE (azimuth, elevation) (deg²)")
        rows = []
        for row in table["rows"]:
            m = ours.get(row["variant"]) if row["variant"] else None
            mine = [m.metrics.get(k) for k in keys] if m else [None] * len(own)
            name = row["variant"] or "–"
            if m and (status or {}).get(m.name) == "not learned":
                name += " (**not learned**: Learning audit)"
            rows.append([row["label"], name, *row["values"], *mine])
        with_ours = any(r["variant"] in ours for r in table["rows"])
        if with_ours and CHANCE in ours:
            rows.append(["chance, ours (no thesis row)", CHANCE, *[None] * len(table["columns"]),
                         *[ours[CHANCE].metrics.get(k) for k in keys]])
        parts += [f"**{thesis_title(table['thesis'])}, {table['table']}**: {table['caption']}. Their data: {table['data']}",
                  "", markdown_table(["row", "posereg variant", *table["columns"], *(own if with_ours else [])],
                                     [r if with_ours else r[: 2 + len(table["columns"])] for r in rows]), ""]
    return "\n".join(parts)


def _audit_section(run: Run, rule: ChanceRule, audit: str) -> list[str]:
    return ["## Learning audit", "",
            "Per variant: optimiser steps, the training loss of the first and last epoch, the best validation "
            f"loss (where a validation slice is carved), and the median errors over the chance baseline's "
            f"(`mean`: the training split's mean pose for every test image). A ratio above {rule.factor:g} "
            "flags the variant; a part chance cannot be beaten on "
            f"(chance median rotation under {fmt(rule.floor('rotation'))} deg, position under "
            f"{fmt(rule.floor('position'))} {run.units}) does not count (its ratio is shown in parentheses)"
            + (f": {rule.factor:g}x chance would have to beat the labels' own error against the truth"
               if rule.label_error else "") + ".", "", audit, ""]


def _dataset_section(run: Run) -> list[str]:
    capture, sfm, split, units = run.capture, run.sfm, run.split, run.units
    lines = ["## Dataset", "", markdown_table(
        ["source", "frames", "image size", "units", "labels", "train", "test", "split", f"extent ({units})",
         f"test to nearest train, median ({units})", "test to nearest train, median (deg)"],
        [[capture["source"], capture["frames"], f"{capture['width']}x{capture['height']}", units,
          sfm["source"], split["train"], split["test"], split["strategy"], split.get("extent"),
          split.get("nearest_train_position_median"), split.get("nearest_train_rotation_deg_median")]],
    )]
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
    return lines


def _labels_section(run: Run) -> list[str]:
    sfm, units = run.sfm, run.units
    err = sfm.get("label_error")
    if sfm["source"] != "sfm":
        text = (f"Labels are the capture's own poses, from {sfm.get('origin') or 'the data set'} "
                f"({sfm['registered']} of {sfm['total']} frames with a pose), not from SfM.")
        if err:
            text += (f" They are off the true poses by a median {fmt(err['position_median'])} {units} and "
                     f"{fmt(err['rotation_median_deg'])} deg (the tracker's noise).")
        return ["", "## Labels", "", text]
    width, height = sfm["image_size"]
    rows = [["images SfM read (px, up to sfm.max_image_size)", f"{width} x {height}"],
            ["reconstructed by the mapper (the others localised in its model; sfm.max_mapped_frames)",
             f"{sfm['mapped']} / {sfm['total']}"],
            ["registered", f"{sfm['registered']} / {sfm['total']}"],
            ["unregistered images", ", ".join(sfm["unregistered"]) or "none"],
            ["3-D points", sfm["points"]],
            ["mean reprojection error (px)", sfm["mean_reprojection_error"]]]
    if err:
        rows += [[f"position RMSE vs ground truth ({units})", err["position_rmse"]],
                 [f"median position error ({units})", err["position_median"]],
                 ["median rotation error (deg)", err["rotation_median_deg"]],
                 ["max rotation error (deg)", err["rotation_max_deg"]]]
        if "localised_position_median" in err:
            rows += [[f"median position error, localised frames only ({units})", err["localised_position_median"]],
                     ["median rotation error, localised frames only (deg)", err["localised_rotation_median_deg"]]]
    return ["", "## Labels", "", markdown_table(["SfM label quality", "value"], rows)]


def _across_seeds_part(methods: list[Method], units: str, within: list[str]) -> list[str]:
    if max(len(m.seeds) for m in methods) < 2:
        return []
    keys = ["position_error_median", "rotation_error_deg_median", *within]
    return [f"Each variant's numbers above are means over its {seed_count_text(methods)}. Across seeds: the mean "
            "with its 95 % Student t interval over seeds (training variation, where the bootstrap intervals give "
            f"the test images' variation); positions in {units}.", "", seeds_table(methods, keys, units), ""]


def _results_section(run: Run, within: list[str], angle_error: str) -> list[str]:
    units = run.units
    return ["", "## Results", "",
            f"Errors on the test split in {units} and degrees (geodesic rotation error `2·acos(|⟨q̂,q⟩|)`). "
            "`% within_*` columns: share of test images inside both bounds; a failed image counts as outside; "
            + ("angle bounds on the geodesic error." if angle_error == "geodesic" else
               f"angle bounds on {THESES['000']}'s Euler-angle distance (`_euler`; `evaluate.angle_error`), "
               "the geodesic ones beside them in metrics.json."), "",
            threshold_table(run.methods, units, within), "", *_across_seeds_part(run.methods, units, within),
            "Further metrics: the lag-1 autocorrelation of each error along the test sequence (`_lag1`, Claims), "
            f"percentiles, {THESES['000']}'s Euler-angle distance (not a rotation metric; beside the "
            f"geodesic error, never instead of it), {THESES['002']}'s pose MSE, mean error per axis "
            f"({units}; yaw in degrees).", "", extra_table(run.methods, units), ""]


def _claims_section(ctx: Context, claims: str) -> list[str]:
    return ["## Claims", "",
            "Each claim of the three theses (`report.claims`; README \"Claims and several seeds\") compares methods a "
            "and b on the same test images. The estimand is the difference of the metric, a − b (each side's statistic the mean "
            "over its training seeds; negative: a has the lower error). Its standard error counts the test images "
            "(a paired bootstrap, widened by the trajectory's factor: test frames in capture order are correlated, "
            "so an image counts as 1 / (frames per independent image)) and, with several seeds, the training "
            "seeds; the interval and p are both from it. Each claim is tested in the statistic its thesis states "
            "(`% within` a bound, a mean or a median error, the small-NORB MSE; a share's a − b is in percentage "
            "points, higher is better). Kinds: *better than* (two-sided test of 0, its 95 % interval), "
            "*ties with* (inside ± margin, TOST), *no worse than* (not worse by more than the margin, one-sided): "
            f"a one-sided test at alpha {fmt(ctx.alpha)} reads, and prints, the {fmt(100 * (1 - 2 * ctx.alpha))} % "
            "interval. Each margin is fixed in advance in `claims.yaml`, in the statistic's units, with its reason "
            "(the labels' own error, a gap the thesis calls no difference); none is estimated from these data. The verdicts "
            f"of one run are one family, Holm-adjusted at alpha {fmt(ctx.alpha)}: **supported**, **reversed** (b "
            "better), **not supported** (a tie where a difference was claimed, or a difference where a tie was; "
            "at Bonferroni's alpha / m), else **inconclusive**; *detectable* is the smallest difference the run "
            "finds with 80 % power at alpha / m. "
            "Our data are simulated, not the theses' captures: a verdict says what holds here.", "", claims, ""]


@dataclass(frozen=True)
class Findings:
    """What the report concludes, computed once: the learning audit, the claims, the headline variant."""

    rule: ChanceRule
    audit: str  # the learning audit's table
    status: dict[str, str]  # each variant's learning status
    ctx: Context
    claims: str  # the claims' markdown
    verdicts: dict[str, int]
    lead: Headline | None
    results: tuple[Judged, ...] = ()  # every claim on this run, in the Claims table's order


def findings(run: Run) -> Findings:
    r = run.report
    rule = ChanceRule.of(r, run.sfm.get("label_error"))
    audit, status = learning_audit(run.methods, rule)
    ctx = claim_context(r, run.methods, run.capture, status, rule)
    results, skipped = judge_run(r.claims, run.methods, run.capture, ctx)
    return Findings(rule, audit, status, ctx, claims_markdown(results, skipped, run.methods, ctx),
                    verdict_counts(results), headline(run), tuple(results))


def build_report(root: Path, run: Run, figures: list[tuple[str, str]], fig_dir: Path | None = None,
                 found: Findings | None = None) -> str:
    """The report's markdown (``figures``: (caption, path) pairs; ``root``: the repository, for the lineage;
    ``fig_dir``: the figures folder, where the lineage draws the DAG; ``found``: :func:`findings` of ``run``).
    A thesis protocol's run (``run.protocol``) adds its Protocol section, and its Published section shows
    the thesis's own tables only."""
    r, angle_error = run.report, Evaluate.of(run.params).angle_error
    within = shown_within(run.thresholds, angle_error)  # the threshold columns in the order params.yaml lists them
    f = found or findings(run)
    summary = summary_section(run.methods, run.units, f.rule, list(r.baselines), run.skipped,
                              f.lead)
    protocol = run.protocol
    lines = ["## Summary", "", *summary, "", *(protocol["section"] if protocol else []),
             *_audit_section(run, f.rule, f.audit), *_dataset_section(run), *_labels_section(run),
             *_results_section(run, within, angle_error), *_claims_section(f.ctx, f.claims),
             "## Published numbers beside ours", "",
             published_section(run.methods, run.capture, within, protocol["tables"] if protocol else None, f.status),
             "## Head to head", "", head_to_head_tables(run.methods), "## Figures", ""]
    lines += [f"![{caption}]({path})\n" for caption, path in figures]
    lines += ["## Lineage", "", lineage(root, run.methods, run.inputs.models, fig_dir)]
    body = "\n".join(["## Conclusion", "", *conclusion(run, f.lead, f.status, f.verdicts, f.rule, f.results), *lines])
    return "\n".join(["# posereg report", "", contents(body), "", body]) + "\n"
