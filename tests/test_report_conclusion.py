"""The report's generated conclusion, headline metrics and DVC plot tables on planted results: each sentence
says what the numbers beside it say, the headline variant is the one fixed in advance, and a bad
``report.headline`` is one line."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from conftest import BASE
from posereg import stats
from posereg.errors import PoseregError
from posereg.report import Findings, Method, Run, headline_metrics
from posereg.report.conclusion import Headline, conclusion, headline
from posereg.report.export import axis_table, cdf_table
from posereg.settings import Report
from test_report import RULE

N = 60


def planted(name: str, pos: float, rot: float, kind: str = "variant", seed: int = 0, arch: str = "posenet") -> Method:
    """A method whose errors are ``pos`` and ``rot`` times uniform(0.5, 1.5) noise, with full prediction columns."""
    rng = np.random.default_rng(seed)
    pos_err, rot_err = pos * rng.uniform(0.5, 1.5, N), rot * rng.uniform(0.5, 1.5, N)
    table = pd.DataFrame({"image": [f"{i:03d}.png" for i in range(N)], "position_error": pos_err,
                          "rotation_error_deg": rot_err})
    for c in ("tx", "ty", "tz"):
        table[f"ref_{c}"] = np.linspace(0, 1, N)
        table[f"pred_{c}"] = table[f"ref_{c}"] + pos_err / np.sqrt(3)
    for c, v in zip(("qw", "qx", "qy", "qz"), (1.0, 0.0, 0.0, 0.0)):
        table[f"ref_{c}"] = table[f"pred_{c}"] = v
    metrics = {"position_error_median": float(np.median(pos_err)), "rotation_error_deg_median": float(np.median(rot_err)),
               "position_error_median_ci_low": float(np.quantile(pos_err, 0.4)),
               "position_error_median_ci_high": float(np.quantile(pos_err, 0.6))}
    return Method(name, metrics, table, kind, {}, {"steps": 20, "epochs_run": 2}, arch if kind == "variant" else None,
                  [0] if kind == "variant" else [])


def run_of(methods: list[Method], headline_name: str | None = "v1", **split) -> Run:
    params = {**BASE, "report": {**BASE["report"], "headline": headline_name}, "combine": {},
              "models": {m.name: {"arch": m.arch} for m in methods if m.kind == "variant"}}
    return Run(params, None, {"source": "synthetic_room", "frames": 200, "units": "m"}, {"source": "sfm"},
               {"train": 140, "test": N, "strategy": "random", "nearest_train_position_median": 0.05,
                "nearest_train_rotation_deg_median": 2.0, **split}, [], methods, {}, Report.of(params))


METHODS = [planted("v1", 0.10, 3.0), planted("v2", 0.05, 6.0, seed=1), planted("mean", 1.0, 30.0, "baseline", 2),
           planted("retrieve", 0.05, 2.0, "baseline", 3), planted("localize", 0.002, 0.1, "baseline", 4)]


def text_of(run: Run, status: dict | None = None, verdicts: dict | None = None) -> str:
    status = {"v1": "learned", "v2": "learned"} if status is None else status
    return "\n".join(conclusion(run, headline(run), status, verdicts or {"descriptive": 8}, RULE))


def test_the_conclusion_leads_with_the_variant_fixed_in_advance_and_its_paired_difference_to_retrieval():
    run = run_of(METHODS)
    text = text_of(run)
    assert "2 variants of 1 architecture (posenet)" in text and "one training seed" in text
    assert "`v1` (fixed before the run by `report.headline`)" in text
    # v1's median is about twice retrieval's: worse, with the interval of the same paired comparison
    c = stats.compare(METHODS[0].predictions["position_error"], METHODS[3].predictions["position_error"], "median")
    low, high = c.interval()
    assert low > 0 and f"{c.difference:.4g} m higher in position [95 %: {low:.4g}, {high:.4g}]" in text
    assert "it is worse in position" in text
    # the lowest medians are named as picked after the fact, v2 in position, v1 in rotation
    assert "position `v2`" in text and "rotation `v1`" in text and "picked after the fact" in text
    assert "Structure-based localisation" in text and "x more accurate than the headline" in text
    assert "A test frame's nearest training frame is a median 0.05 m away" in text
    assert "None was judged: 8 claims apply" in text and "seeds: [0, 1, 2]" in text
    assert "All 2 variants judged learned" in text


def test_without_a_fixed_headline_the_best_is_led_with_and_said_to_be_picked_after_the_fact():
    run = run_of(METHODS, None)
    assert headline(run) == Headline(METHODS[1], "after the fact")
    assert "the lowest median position error of 2 variants, picked after the fact, so biased low" in text_of(run)


def test_a_headline_that_is_not_a_variant_of_the_run_is_one_line_naming_the_param():
    with pytest.raises(PoseregError, match=r"report.headline: expected one of \['v1', 'v2'\], got 'nope'"):
        headline(run_of(METHODS, "nope"))
    with pytest.raises(PoseregError, match="report.headline"):
        headline(run_of(METHODS, "mean"))  # a baseline is not a variant


def test_the_conclusion_names_who_did_not_learn_and_the_verdicts():
    run = run_of(METHODS)
    text = text_of(run, {"v1": "learned", "v2": "not learned"}, {"supported": 2, "inconclusive": 1, "reversed": 1})
    assert "1 of 2 variants did not learn" in text and "`v2`" in text
    assert "4 were judged: 2 supported, 1 reversed, 1 inconclusive" in text


def test_the_headline_metrics_are_a_dozen_numbers_and_the_plots_share_one_grid():
    run = run_of(METHODS)
    found = Findings(RULE, "", {"v1": "learned", "v2": "learned"}, None, "", {"supported": 1}, headline(run))
    out = headline_metrics(run, found)
    flat = [v for group in out.values() for v in group.values()]
    assert 12 <= len(flat) <= 24, len(flat)
    assert out["headline"]["variant"] == "v1" and out["best_position"]["variant"] == "v2"
    assert out["headline"]["position_median"] == METHODS[0].metrics["position_error_median"]
    assert out["variants"] == {"trained": 2, "learned": 2} and out["claims"]["supported"] == 1
    cdf = cdf_table(run, found, "position_error")
    assert list(cdf.columns) == ["position_error", "headline", "mean", "retrieve", "localize"]
    # each column is the share of test images at or under the grid's error: the empirical CDF, to 1 at the top
    x = cdf["position_error"].to_numpy()
    errors = METHODS[0].predictions["position_error"].to_numpy()
    assert cdf["headline"].tolist() == [float(np.mean(errors <= v)) for v in x] and cdf["mean"].iloc[-1] == 1.0
    axes = axis_table(run, found)
    assert axes["axis"].tolist() == ["x", "y", "z"]
    assert axes["headline"].iloc[0] == pytest.approx(np.mean(errors / np.sqrt(3)))


def test_every_metric_header_is_words_that_a_markdown_table_cell_can_hold():
    from posereg.report.tables import EXTRA, METRIC_WORDS, metric_words

    keys = [*METRIC_WORDS, *EXTRA, "within_0.25m_2deg", "within_5pct_extent_10deg", "within_1cm_10deg_euler"]
    words = [metric_words(k, "m") for k in keys]
    assert not any("|" in w for w in words) and len(set(words)) == len(set(keys))  # one header per metric
    assert metric_words("within_0.25m_2deg", "m") == "% within 0.25 m and 2°"


def test_the_conclusion_says_in_words_what_each_decided_claim_found():
    """One line per decided claim, as the Claims table has it (its number, the difference, interval and Holm p), and
    the inconclusive ones by number; a claim outside the run's setting is not among them."""
    from dataclasses import replace

    from posereg.claims import Claim, Judged
    from posereg.text import fmt

    rng = np.random.default_rng(0)
    a = rng.uniform(0.05, 0.15, (N, 3))
    b = a + 0.05 + rng.normal(0, 0.01, (N, 3))
    better = stats.compare(a, b, "median")
    source = "SpaceYNet thesis, Fig 5.2"
    supported = Judged(Claim("v1", "v2", "position_error_median", source, "v1 wins"), "judged", comparison=better,
                       p_adjusted=0.004, verdict="supported", alpha=0.05)
    reversed_ = replace(supported, claim=Claim("v2", "v1", "position_error_median", source, "v2 wins"),
                        comparison=stats.compare(b, a, "median"), verdict="reversed")
    tie = replace(supported, claim=Claim("v1", "v2", "position_error_median", source, "alike", kind="tie",
                                         margin=0.01), margin=0.01, verdict="not supported")
    outside = replace(supported, status="outside setting", verdict="")
    weak = replace(supported, verdict="inconclusive", note="v2 did not learn (Learning audit)")
    verdicts = {"supported": 1, "reversed": 1, "not supported": 1, "inconclusive": 1}
    text = "\n".join(conclusion(run_of(METHODS), None, {"v1": "learned", "v2": "learned"}, verdicts, RULE,
                                (supported, reversed_, tie, outside, weak)))
    low, high = better.interval(0.95)
    assert low < better.difference < high < 0
    assert (f"- **supported** (#1): `v1` better than `v2` in median position error ({source}). It holds here too: "
            f"a − b = {fmt(better.difference)} m [{fmt(low)}, {fmt(high)}] (95 %), Holm p 0.004.") in text
    assert "- **reversed** (#2): `v2` better than `v1` in median position error" in text
    assert "The opposite holds here: `v1` is the better: a − b = " in text
    assert ("- **not supported** (#3): `v1` ties with `v2` in median position error" in text
            and "Here the two differ by more than the margin" in text and "(90 %, margin ±0.01 m)" in text)
    assert "- **inconclusive**: #5 `v1` vs `v2` (median position error); for each, Claims names the seeds and test frames" in text
    assert "#4" not in text
    assert "4 were judged: 1 supported, 1 reversed, 1 not supported, 1 inconclusive" in text
