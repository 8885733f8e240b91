"""The report's first words: what was run, what it found and how sure it is, in sentences generated from the
numbers the rest of the report prints (nothing here is computed that a table below does not show).

The headline variant is fixed before the run (``report.headline``), so its numbers are not the best of many
picked after the fact; the best of the variants is named beside it, marked as picked after the fact.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from posereg.chance import CHANCE
from posereg.claims import METRICS, Judged
from posereg.report.audit import PART_KEYS, RETRIEVAL, ChanceRule, find, median_difference
from posereg.report.load import Method, Run
from posereg.report.tables import metric_words, seed_count_text, with_interval
from posereg.text import fmt
from posereg.variants import read_headline

LOCALIZE = "localize"
COLUMNS = {"position": "position_error", "rotation": "rotation_error_deg"}


@dataclass(frozen=True)
class Headline:
    """The variant the report leads with and how it was chosen."""

    method: Method
    chosen: str  # "in advance" (report.headline) or "after the fact" (the lowest median position error)


def headline(run: Run) -> Headline | None:
    """``report.headline``'s variant, or with ``headline: null`` the variant of least median position error
    (marked as picked after the fact). None where no variant has a finite position error."""
    variants = [m for m in run.methods if m.kind == "variant"]
    name = read_headline(run.params)  # one of the run's variants (the variants stage refused any other)
    if name is not None:
        return Headline(find(variants, name), "in advance")
    best = best_variant(variants, PART_KEYS["position"])
    return Headline(best, "after the fact") if best else None


def best_variant(variants: list[Method], key: str) -> Method | None:
    finite = [m for m in variants if np.isfinite(m.metrics.get(key, np.inf))]
    return min(finite, key=lambda m: m.metrics[key], default=None)


def _unit(part: str, units: str) -> str:
    return "°" if part == "rotation" else f" {units}"


def _against(h: Method, other: Method, units: str) -> tuple[str, str]:
    """The paired median differences to ``other`` in words, ``0.011 m higher in position [95 %: -0.012, 0.034]``
    per part, and what they show: ``neither difference is shown at this run's precision``, or which is."""
    phrases, shown = [], []
    for part, column in COLUMNS.items():
        c = median_difference(h, other, column)
        low, high = c.interval()
        u = _unit(part, units)
        phrases.append(f"{fmt(abs(c.difference))}{u} {'higher' if c.difference > 0 else 'lower'} in {part} "
                       f"[95 %: {fmt(low)}, {fmt(high)}]")
        if low > 0 or high < 0:
            shown.append(f"{'worse' if low > 0 else 'better'} in {part}")
    verdict = ("neither difference is shown at this run's precision" if not shown else
               "it is " + " and ".join(shown) + (", the other difference not shown" if len(shown) == 1 else ""))
    return " and ".join(phrases), verdict


def _run_sentence(run: Run) -> str:
    variants = [m for m in run.methods if m.kind == "variant"]
    archs = sorted({m.arch for m in variants if m.arch})
    capture, split = run.capture, run.split
    labels = "SfM labels" if run.sfm.get("source") == "sfm" else "the capture's own poses as labels"
    baselines = [m.name for m in run.methods if m.kind == "baseline"]
    kinds = f"{len(archs)} architecture{'s' if len(archs) != 1 else ''} ({', '.join(archs)})"
    return (f"**What was run.** {len(variants)} variants of {kinds} were trained "
            f"with {seed_count_text(run.methods)} each on the `{capture['source']}` capture ({capture['frames']} "
            f"frames, {labels}; {split.get('train')} training and {split.get('test')} test frames, "
            f"`{split.get('strategy')}` split) and scored on the test frames beside the baselines "
            f"{', '.join(f'`{b}`' for b in baselines) or 'none'}.")


def _headline_sentence(run: Run, h: Headline) -> list[str]:
    m, units = h.method, run.units
    how = ("fixed before the run by `report.headline`" if h.chosen == "in advance" else
           f"the lowest median position error of {sum(x.kind == 'variant' for x in run.methods)} variants, picked "
           "after the fact, so biased low; set `report.headline` to fix it in advance")
    text = (f"**Headline.** `{m.name}` ({how}) has a median position error of "
            f"{with_interval(m.metrics, PART_KEYS['position'])} {units} and a median rotation error of "
            f"{with_interval(m.metrics, PART_KEYS['rotation'])}° (95 % intervals over the test images).")
    lines = [text]
    retrieval = find(run.methods, RETRIEVAL)
    if retrieval is not None:
        differences, verdict = _against(m, retrieval, units)
        lines.append(f"Against image retrieval (the nearest training image's pose), on the same test images its median "
                     f"errors are {differences}: {verdict}.")
    variants = [x for x in run.methods if x.kind == "variant"]
    best = {part: best_variant(variants, key) for part, key in PART_KEYS.items()}
    if h.chosen == "in advance" and len(variants) > 1:
        picks = "; ".join(f"{part} `{b.name}` {fmt(b.metrics[PART_KEYS[part]])}{_unit(part, units)}"
                          for part, b in best.items() if b is not None)
        lines.append(f"The lowest medians of the {len(variants)} variants ({picks}) are picked after the fact, each "
                     "the least of many noisy runs: they are biased low and are not the headline.")
    return lines


def _baselines_sentence(run: Run, h: Headline | None) -> list[str]:
    units, lines = run.units, []
    localize, retrieval = find(run.methods, LOCALIZE), find(run.methods, RETRIEVAL)
    key = PART_KEYS["position"]
    if localize is not None and h is not None:
        ratio = h.method.metrics[key] / localize.metrics[key] if localize.metrics.get(key) else np.inf
        lines.append(f"**Baselines.** Structure-based localisation (SIFT matched to a map of the training frames) reaches "
                     f"{with_interval(localize.metrics, key)} {units}, "
                     + (f"{fmt(ratio)}x more accurate than the headline in position."
                        if ratio >= 1 else f"{fmt(1 / ratio)}x less accurate than the headline in position."))
    elif LOCALIZE in run.skipped:
        lines.append(f"**Baselines.** Structure-based localisation does not apply here: {run.skipped[LOCALIZE]}.")
    near = run.split.get("nearest_train_position_median")
    if near is not None and not lines:
        lines.append("**Baselines.**")
    if near is not None:
        text = (f"A test frame's nearest training frame is a median {fmt(near)} {units} away "
                f"({fmt(run.split.get('nearest_train_rotation_deg_median'))}°)")
        if retrieval is not None:
            text += (f"; retrieval's median error is {fmt(retrieval.metrics[key])} {units}: a method at that level "
                     "has done no better than recall the nearest training view")
        lines.append(text + ".")
    return lines


_CLAIM_WORDS = {"position_within_1cm": "% within 1 cm", "position_within_2cm": "% within 2 cm",
                "rotation_within_10deg": "% within 10°", "azimuth_elevation_mse": "azimuth-elevation MSE"}


def _found(j: Judged) -> str:
    """What a decided claim's verdict says held here, in words."""
    if j.verdict == "supported":
        return "It holds here too"
    if j.verdict == "reversed":
        return (f"Here `{j.claim.a}` is worse by more than the margin" if j.claim.kind == "no_worse"
                else f"The opposite holds here: `{j.claim.b}` is the better")
    return ("Here the two differ by more than the margin" if j.claim.kind == "tie"
            else "Here the two differ by less than the margin")


def _metric(j: Judged, units: str) -> str:
    """A claim's statistic in words, without its unit: ``% within 2 cm``, ``median rotation error``."""
    return _CLAIM_WORDS.get(j.claim.metric) or re.sub(r" \([^)]*\)$", "", metric_words(j.claim.metric, units))


def claim_words(j: Judged, units: str) -> str:
    """One decided claim of the Claims table in sentences: ``` `a` better than `b` in % within 2 cm (its source).
    It holds here too: a − b = 68.89 pp [30.29, 100] (95 %), Holm p 0.01.```"""
    unit = {"pp": " pp", "deg": "°", "deg2": " deg²", "length": f" {units}"}[METRICS[j.claim.metric].unit]
    low, high = j.interval
    margin = f", margin ±{fmt(j.margin)}{unit}" if j.margin and j.verdict == "not supported" else ""
    return (f"`{j.claim.a}` {j.claim.relation} `{j.claim.b}` in {_metric(j, units)} ({j.claim.source}). {_found(j)}: "
            f"a − b = {fmt(j.comparison.difference)}{unit} [{fmt(low)}, {fmt(high)}] ({fmt(100 * j.level)} %"
            f"{margin}), Holm p {fmt(j.p_adjusted)}" + (f"; {j.note}" if j.note else "") + ".")


def _claims_sentence(run: Run, verdicts: dict[str, int], results: tuple[Judged, ...] = ()) -> str:
    decided = {k: verdicts.get(k, 0) for k in ("supported", "reversed", "not supported")}
    judged = sum(decided.values()) + verdicts.get("inconclusive", 0)
    if judged:
        parts = [f"{n} {k}" for k, n in decided.items() if n] + (
            [f"{verdicts['inconclusive']} inconclusive"] if verdicts.get("inconclusive") else [])
        text = (f"**Claims.** Of the theses' claims made on this kind of capture, {judged} were judged: "
                f"{', '.join(parts)} (Claims; verdicts at a family-wise error rate of {fmt(run.report.alpha)}).")
        return "\n".join([text, *_claims_found(run, results)])
    described = verdicts.get("descriptive", 0)
    if described:
        return (f"**Claims.** None was judged: {described} claims apply to this capture, but with one training seed "
                "a method's training variation is unmeasured. `seeds: [0, 1, 2]` in params.yaml, or a thesis "
                "protocol (`python -m posereg protocol <name>`), judges them.")
    outside = verdicts.get("outside setting", 0)
    return ("**Claims.** None applies to this capture" + (f" ({outside} were made on other captures)" if outside else "")
            + ": run a thesis protocol (`python -m posereg protocol <name>`) to judge them.")


def _claims_found(run: Run, results: tuple[Judged, ...]) -> list[str]:
    """One line per decided claim, what it found, then the inconclusive ones by number: the Claims table's
    verdicts in words."""
    numbered = [(i, j) for i, j in enumerate(results, start=1) if j.status == "judged"]
    lines = [f"- **{j.verdict}** (#{i}): {claim_words(j, run.units)}" for i, j in numbered
             if j.verdict in ("supported", "reversed", "not supported")]
    weak = [f"#{i} `{j.claim.a}` vs `{j.claim.b}` ({_metric(j, run.units)})" for i, j in numbered
            if j.verdict == "inconclusive"]
    if weak:
        lines.append(f"- **inconclusive**: {', '.join(weak)}; for each, Claims names the seeds and test frames "
                     "that would decide it.")
    return [""] + lines if lines else []


def learning_sentence(methods: list[Method], rule: ChanceRule, status: dict[str, str]) -> str:
    """The report's one word on learning (the Conclusion's last paragraph): who did not learn, or that all
    judged did, and who could not be judged."""
    n = sum(m.kind == "variant" for m in methods)
    if find(methods, CHANCE) is None:
        return "**Learning.** Not judged: the chance baseline `mean` is not in `report.baselines`."
    flagged = sorted(name for name, s in status.items() if s == "not learned")
    unjudged = sorted(name for name, s in status.items() if s == "not judged")
    if flagged:
        text = (f"**Learning.** {len(flagged)} of {n} variants did not learn (a median error above "
                f"{rule.factor:g}x chance's): {', '.join(f'`{x}`' for x in flagged)}; a claim with one of them "
                "compares against a row at chance (Claims).")
    elif n > len(unjudged):
        text = (f"**Learning.** All {n - len(unjudged)} variants judged learned: each median error counted is at "
                f"most {rule.factor:g}x that of chance (the training split's mean pose).")
    else:
        text = "**Learning.**"
    if unjudged:
        text += (f" Learning not judged for {', '.join(unjudged)}: no part of the pose they predict is judged on "
                 "this capture (Learning audit).")
    return text


def conclusion(run: Run, h: Headline | None, status: dict[str, str], verdicts: dict[str, int],
               rule: ChanceRule, results: tuple[Judged, ...] = ()) -> list[str]:
    """The report's first section: sentences on what was run and what it found (markdown paragraphs), led by
    the headline variant ``h`` (:func:`headline`)."""
    paragraphs = [_run_sentence(run)]
    if h is not None:
        paragraphs.append(" ".join(_headline_sentence(run, h)))
    paragraphs.append(" ".join(_baselines_sentence(run, h)))
    paragraphs += [_claims_sentence(run, verdicts, results), learning_sentence(run.methods, rule, status)]
    return [p for para in paragraphs if para for p in (para, "")]
