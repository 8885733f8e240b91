"""Claims from params.yaml: validation, verdicts on planted predictions, the defaults and the published tables."""

import dataclasses
import re
from pathlib import Path

import numpy as np
import scipy.stats
import pandas as pd
import pytest

from posereg.claims import METRICS, SETTINGS, Claim, Context, compare_claim, judge, parse_claims, read_claims, setting_of
from posereg.errors import PoseregError
from posereg.published import load_published

METHODS = {
    "posenet", "posenet_bn", "posenet_bn_scaled_l2", "posenet_bn_l1", "posenet_bn_scaled_l1", "posenet_bn_large",
    "posenet_bn_l1_large", "posenet_bn_nodropout", "contextualnet", "spaceynet_v1", "spaceynet_v2", "posecap",
    "posecap_split", "emposecap", "mean", "retrieve", "localize",
}
THESES = Path(__file__).resolve().parents[2] / "shared" / "seeds"
GOOD = {"a": "posenet_bn", "b": "posenet", "metric": "position_error_median", "source": "000 Table 3.2",
        "statement": "BN beats LRN"}


def table(position, rotation, images=None) -> pd.DataFrame:
    images = [f"img{i:03d}.png" for i in range(len(position))] if images is None else images
    return pd.DataFrame({"image": images, "position_error": position, "rotation_error_deg": rotation,
                         "pred_tx": 0.0})


def planted(n_seeds: int, n_images: int = 120, seed: int = 0) -> dict:
    """posenet_bn's errors are half of posenet's on every image, plus noise; posenet's rows are shuffled."""
    rng = np.random.default_rng(seed)
    base = rng.exponential(1.0, size=n_images) + 0.5
    out = {"posenet_bn": [], "posenet": []}
    for _ in range(n_seeds):
        noise = rng.normal(0, 0.05, size=(2, n_images))
        out["posenet_bn"].append(table(0.5 * base + np.abs(noise[0]), 10 * base))
        worse = table(base + np.abs(noise[1]), 10 * base)
        out["posenet"].append(worse.sample(frac=1.0, random_state=1).reset_index(drop=True))
    return out


def claim(**changes) -> Claim:
    return parse_claims([{**GOOD, **changes}], METHODS)[0]


def test_parse_claims_reads_a_valid_entry():
    (got,) = parse_claims([{**GOOD, "margin": "0.5 cm", "margin_reason": "labels", "kind": "tie",
                            "settings": ["ultrasound"]}], METHODS)
    assert got == Claim("posenet_bn", "posenet", "position_error_median", "000 Table 3.2", "BN beats LRN", "tie",
                        ("ultrasound",), 0.005, "labels")
    assert got.margin_in("cm") == pytest.approx(0.5) and got.margin_in("mm") == pytest.approx(5.0)
    assert claim().kind == "better" and claim().settings == SETTINGS and claim().margin == 0.0
    share = claim(metric="position_within_2cm", margin="2 pp", margin_reason="the thesis")
    assert share.margin_in("m") == 2.0 and METRICS[share.metric].expected_sign == +1
    assert METRICS[share.metric].statistic_for("cm").threshold == pytest.approx(2.0)
    assert METRICS[share.metric].statistic_for("m").threshold == pytest.approx(0.02)


@pytest.mark.parametrize("entry, message", [
    ({**GOOD, "a": "posenet_xl"}, r"report\.claims\[1\]\.a: expected one of"),
    ({**GOOD, "b": "posenet_bn"}, r"report\.claims\[1\]\.b: expected a method other than a"),
    ({**GOOD, "metric": "within_1cm"}, r"report\.claims\[1\]\.metric: expected one of"),
    ({**GOOD, "kind": "worse"}, r"report\.claims\[1\]\.kind: expected one of"),
    ({**GOOD, "settings": ["moon"]}, r"report\.claims\[1\]\.settings: expected a non-empty list of ultrasound"),
    ({**GOOD, "colour": "red"}, r"report\.claims\[1\]\.colour: unknown key"),
    ({k: v for k, v in GOOD.items() if k != "statement"}, r"report\.claims\[1\]\.statement: missing"),
    ({**GOOD, "source": ""}, r"report\.claims\[1\]\.source: expected a non-empty string"),
    ({**GOOD, "margin": -1}, r"report\.claims\[1\]\.margin: expected '<number> <unit>', a positive number in m or cm"),
    ({**GOOD, "margin": 0.1}, r"report\.claims\[1\]\.margin: expected '<number> <unit>'.*fixed in advance, got 0\.1"),
    ({**GOOD, "margin": "2 pp"}, r"report\.claims\[1\]\.margin: expected .* in m or cm or mm"),
    ({**GOOD, "metric": "position_within_2cm", "margin": "1 cm"}, r"margin: expected .* in pp"),
    ({**GOOD, "margin": "1 cm"}, r"report\.claims\[1\]\.margin_reason: missing"),
    ({**GOOD, "kind": "tie"}, r"report\.claims\[1\]\.margin: .*a tie claim needs one, got None"),
    ("posenet_bn > posenet", r"report\.claims\[1\]: expected a mapping"),
])
def test_parse_claims_names_the_bad_key(entry, message):
    with pytest.raises(PoseregError, match=message):
        parse_claims([GOOD, entry], METHODS)


def test_parse_claims_wants_a_list():
    with pytest.raises(PoseregError, match=r"report\.claims: expected a list"):
        parse_claims(GOOD, METHODS)


def test_default_claims_parse_name_their_thesis_and_setting():
    claims = parse_claims(read_claims("theses"), METHODS)
    assert len(claims) == 31
    theses = {"Ultrasound PoseNet thesis": "ultrasound", "SpaceYNet thesis": "robot", "PoseCap thesis": None}
    for c in claims:
        thesis = next(t for t in theses if c.source.startswith(t) or t in c.source)
        assert theses[thesis] is None or c.settings == (theses[thesis],), c.name
        assert c.statement.startswith(("Position", "Rotation")) or c.metric == "azimuth_elevation_mse", c.name
        assert c.margin > 0 and c.margin_reason and "l. " in c.statistic_source, c.name  # fixed, with its reason
    by_pair = {(c.a, c.b): [x for x in claims if (x.a, x.b) == (c.a, c.b)] for c in claims}
    # the ultrasound PoseNet thesis states Table 3.2 in % within and compares BN's rotation by its mean angle
    ultrasound = [c for c in claims if c.settings == ("ultrasound",)]
    assert {c.metric for c in ultrasound} == {"position_within_2cm", "rotation_within_10deg", "rotation_error_deg_mean"}
    assert [c.metric for c in by_pair["posenet_bn", "posenet"]] == ["position_within_2cm", "rotation_error_deg_mean"]
    assert {c.metric for c in claims if "PoseCap thesis" in c.source and c.settings == ("handheld",)} <= {
        "position_error_median", "rotation_error_deg_median"}
    assert {c.metric for c in claims if c.settings == ("turntable",)} == {"azimuth_elevation_mse"}
    kinds = {(c.a, c.b, c.metric): c.kind for c in claims}
    assert kinds["posenet_bn_l1", "posenet_bn_scaled_l1", "position_within_2cm"] == "tie"
    assert kinds["posenet_bn_l1", "posenet_bn", "rotation_within_10deg"] == "tie"
    assert kinds["posenet_bn_large", "posenet_bn", "position_within_2cm"] == "better"  # in % within, accuracy rose
    assert kinds["retrieve", "posenet_bn", "position_error_median"] == "no_worse"
    assert {c.margin_in("cm") for c in ultrasound if c.metric.endswith(("2cm", "10deg"))} == {2.0}
    for added in [("posenet_bn_l1", "posenet"), ("posenet_bn_l1", "posenet_bn_l1_large"), ("spaceynet_v2", "contextualnet"),
                  ("posecap", "posenet"), ("posecap_split", "posenet"), ("emposecap", "posenet")]:
        assert added in by_pair, added


@pytest.mark.skipif(not THESES.is_dir(), reason="the theses' texts (../shared/seeds) are not on this machine")
def test_each_claims_statistic_is_cited_at_a_line_that_states_it():
    """Every number a claim's statistic_source quotes is on a line it cites (or within 2 lines of one)."""
    files = {"Ultrasound PoseNet thesis": "000", "SpaceYNet thesis": "001", "PoseCap thesis": "002"}
    for c in parse_claims(read_claims("theses"), METHODS):
        thesis = next(code for name, code in files.items() if name in c.source)
        lines = next(THESES.glob(f"{thesis}_*.txt")).read_text().splitlines()
        cited = set()
        for first, last in re.findall(r"(\d+)(?:-(\d+))?", " ".join(re.findall(r"l\. ([\d, -]+)", c.statistic_source))):
            cited |= set(range(int(first), int(last or first) + 1))
        assert cited, c.name
        text = " ".join(" ".join(lines[max(i - 3, 0): i + 2]) for i in sorted(cited))
        for number in re.findall(r"\d+\.\d\d(?!\d)", c.statistic_source):
            assert number in text, (c.name, number)


def context(**changes) -> Context:
    return Context(**{"setting": "handheld", "trained": {"posenet_bn", "posenet"}, "units": "m", "alpha": 0.05,
                      **changes})


def test_planted_difference_over_seeds_is_supported_and_its_swap_reversed():
    predictions = planted(n_seeds=3)
    got, swapped = judge([claim(), claim(a="posenet", b="posenet_bn")], predictions, context())
    assert got.status == "judged" and got.family == 2 and got.comparison.seeds == (3, 3)
    low, high = got.interval
    assert high < 0 and got.test.p < 1e-6 and got.verdict == "supported"
    assert got.p_adjusted == pytest.approx(min(1.0, 2 * min(got.test.p, swapped.test.p)))
    assert swapped.verdict == "reversed"
    assert swapped.comparison.difference == pytest.approx(-got.comparison.difference)
    per_seed = [np.median(a["position_error"]) - np.median(b.set_index("image").loc[a["image"], "position_error"])
                for a, b in zip(predictions["posenet_bn"], predictions["posenet"])]
    assert got.comparison.difference == pytest.approx(np.mean(per_seed))


def test_one_training_seed_gives_no_verdict_between_trained_methods():
    (got,) = judge([claim()], planted(n_seeds=1), context())
    assert got.status == "descriptive" and got.verdict == "" and "one training seed" in got.reason
    assert got.interval[1] < 0  # the image-level interval is still shown
    # two baselines (one run each, nothing trained) are judged
    (base,) = judge([claim()], planted(n_seeds=1), context(trained=set()))
    assert base.status == "judged" and base.verdict == "supported"


def test_a_method_that_did_not_learn_or_a_part_not_judged_gives_no_verdict():
    (got,) = judge([claim()], planted(n_seeds=3), context(not_learned={"posenet": "could not be judged on learning"}))
    assert got.status == "not judged" and got.reason == "posenet could not be judged on learning" and not got.verdict
    # a method that did not learn is judged all the same, with a note: b better than a row at chance is a finding
    (got,) = judge([claim()], planted(n_seeds=3), context(at_chance={"posenet"}))
    assert got.status == "judged" and got.verdict == "supported" and got.note == "posenet did not learn (Learning audit)"
    (got,) = judge([claim()], planted(n_seeds=3), context(unjudged_parts={"position"}))
    assert got.status == "not judged" and "position is not judged" in got.reason


def test_a_claim_outside_its_setting_is_described_not_judged():
    (got,) = judge([claim(settings=["ultrasound"])], planted(n_seeds=3), context())
    assert got.status == "outside setting" and "made on ultrasound, this run is handheld" in got.reason
    assert got.comparison is not None and got.verdict == ""


def test_identical_methods_tie_and_do_not_support_a_difference():
    predictions = planted(n_seeds=3)
    predictions["posenet"] = [t.copy() for t in predictions["posenet_bn"]]
    tie, better = judge([claim(kind="tie", margin="0.1 m", margin_reason="r"), claim(margin="0.1 m", margin_reason="r")],
                        predictions, context())
    assert (tie.verdict, better.verdict) == ("supported", "not supported")
    assert tie.margin == 0.1  # fixed in advance, not a fraction of b's estimate
    assert tie.level == pytest.approx(0.90) and better.level == pytest.approx(0.95)
    assert tie.interval == pytest.approx(tie.comparison.interval(0.90))  # the interval the TOST reads
    low, high = tie.interval
    assert -0.1 < low and high < 0.1  # a supported tie: its 90 % interval inside +- margin
    (none,) = judge([claim()], predictions, context())  # no margin: never read as a tie
    assert none.margin == 0.0 and none.verdict == "inconclusive"


def test_a_mean_claim_leaves_out_the_images_a_method_failed():
    predictions = planted(n_seeds=3)
    for t in predictions["posenet_bn"]:
        t.loc[0, "position_error"] = np.inf
    (got,) = judge([claim(metric="position_error_mean")], predictions, context())
    assert got.left_out == 1 and np.isfinite(got.comparison.difference) and got.verdict == "supported"


def test_setting_of_a_capture():
    assert setting_of({"source": "synthetic_ultrasound"}) == "ultrasound"
    assert setting_of({"source": "folder", "format": "plus"}) == "ultrasound"
    assert setting_of({"source": "synthetic_turntable", "viewing_sphere": True}) == "turntable"
    assert setting_of({"source": "synthetic_room", "trajectory": "robot"}) == "robot"
    assert setting_of({"source": "synthetic_room", "trajectory": "handheld"}) == "handheld"
    assert setting_of({"source": "folder", "format": "cambridge"}) == "handheld"


def test_methods_tested_on_different_images_are_an_error():
    predictions = planted(n_seeds=1)
    other = predictions["posenet"][0].copy()
    other.loc[0, "image"] = "elsewhere.png"
    predictions["posenet"] = [other]
    with pytest.raises(PoseregError, match=r"different images \(1 only in posenet_bn, 1 only in posenet"):
        compare_claim(claim(), predictions, "m")
    with pytest.raises(PoseregError, match="no predictions for 'posenet'"):
        compare_claim(claim(), {"posenet_bn": planted(1)["posenet_bn"]}, "m")


def test_published_tables_load_with_rows():
    tables = load_published()
    names = {(t["thesis"][:3], t["table"]) for t in tables}
    assert {("000", "Table 3.2"), ("000", "Table 4.1"), ("000", "Table 4.2"), ("001", "Table 5.1"),
            ("002", "Table 4.3"), ("002", "Table 4.4"), ("002", "Table 4.5"), ("002", "Table 4.6")} <= names
    for t in tables:
        assert t["rows"], t["table"]
        assert all(len(r["values"]) == len(t["columns"]) for r in t["rows"])
        assert all(r["variant"] is None or r["variant"] in METHODS for r in t["rows"])
    table_32 = next(t for t in tables if t["table"] == "Table 3.2")
    assert [r["variant"] for r in table_32["rows"]] == [
        "posenet", "posenet_bn", "posenet_bn_scaled_l2", "posenet_bn_l1", "posenet_bn_scaled_l1",
        "posenet_bn_large", "posenet_bn_l1_large", "posenet_bn_nodropout"]


@pytest.mark.skipif(not THESES.is_dir(), reason="the theses' texts (../shared/seeds) are not on this machine")
def test_published_numbers_appear_in_their_seed_text():
    for t in load_published():
        if t["thesis"].startswith("001"):  # OCR'd: decimal commas and lost points, listed in its notes
            continue
        text = (THESES / t["thesis"]).read_text()
        for row in t["rows"]:
            for value in row["values"]:
                if value is not None:
                    assert f"{value:g}" in text, (t["table"], row["label"], value)


def test_report_claims_is_theses_or_a_list():
    assert read_claims([GOOD]) == [GOOD]
    assert len(read_claims("theses")) == 31
    with pytest.raises(PoseregError, match=r"report\.claims: expected 'theses' or a list of claims, got 3"):
        read_claims(3)


def test_a_norb_claim_on_a_capture_without_a_viewing_sphere_is_not_compared():
    (got,) = judge([claim(metric="azimuth_elevation_mse", settings=["turntable"])], planted(n_seeds=3), context())
    assert got.status == "outside setting" and got.comparison is None
    (got,) = judge([claim(metric="azimuth_elevation_mse")], planted(n_seeds=3), context())
    assert got.status == "not judged" and "viewing-sphere" in got.reason


def test_an_inconclusive_claims_plan_is_the_fewest_seeds_per_capture_length_that_bring_its_mde_under_the_margin():
    from posereg import stats
    from posereg.claims import Judged

    # 3 seeds; the images' part 0.3, the seeds' part 0.4 (one seed's variance 3 x 0.16 = 0.48), of which each
    # run's own noise on the images 0.2 (3 x 0.04 = 0.12 of it, which more frames cut too); margin 1.0
    c = stats.Comparison(0.2, 0.5, 2.0, 0.3, 0.4, 60, (3, 3), stats.trajectory(np.arange(60.0)), se_runs=0.2)
    j = Judged(claim(), "judged", comparison=c, margin=1.0, family=4, alpha=0.05)
    t = scipy.stats.t

    def mde(k, f):  # by hand: the parts scaled by frames and seeds, Satterthwaite's df at the seeds' 95 % bound
        images, seeds = 0.09 / f, (0.36 + 0.12 / f) / k
        bound = seeds * (k - 1) / scipy.stats.chi2.ppf(0.05, k - 1)
        df = (images + bound) ** 2 / (images ** 2 / (stats.image_df(c.trajectory) * f) + bound ** 2 / (k - 1))
        return (t.ppf(1 - 0.05 / 4 / 2, df) + t.ppf(0.8, df)) * np.sqrt(images + seeds)

    expected = []
    for factor in (1, 2, 4, 8):  # the first seed count whose detectable difference is under 1.0
        seeds = next((k for k in range(3, 11) if mde(k, factor) < 1.0), None)
        if seeds is not None:
            expected.append((seeds, factor))
    assert j.plans() == expected and len(expected) >= 2  # something decides it, and the plans are exactly these
    assert all(mde(k - 1, f) >= 1.0 for k, f in expected if k > 3)  # one seed fewer would not
    assert expected[0][0] > expected[-1][0]  # a longer capture needs fewer seeds
    assert Judged(claim(), "judged", comparison=c, margin=0.01, family=4, alpha=0.05).plans() == []  # nothing within bounds
    # beyond those bounds: the design with the least training (seeds x factor) up to 100 seeds and 64x, by brute force
    from posereg.claims import FAR_FACTORS, FAR_SEEDS
    for margin in (0.5, 0.3):
        far = [(k, f) for f in FAR_FACTORS for k in range(3, FAR_SEEDS + 1) if mde(k, f) < margin]
        assert far  # the margins are reachable there
        cheapest = min(far, key=lambda d: (d[0] * d[1], d[1]))
        assert Judged(claim(), "judged", comparison=c, margin=margin, family=4, alpha=0.05).cheapest_plan() == cheapest
        assert cheapest[0] > 10 or cheapest[1] > 8  # outside the report's own bounds
    assert Judged(claim(), "judged", comparison=c, margin=0.01, family=4, alpha=0.05).cheapest_plan() is None
    # a better claim whose measured difference is beyond its margin aims at that difference; a tie at its margin
    far = dataclasses.replace(c, difference=-2.0)
    assert Judged(claim(), "judged", comparison=far, margin=0.01, family=4, alpha=0.05).plan_target == 2.0
    wide = Judged(claim(), "judged", comparison=far, margin=0.01, family=4, alpha=0.05).plans()
    assert wide and wide[0] == (next(k for k in range(3, 11) if mde(k, 1) < 2.0), 1)
    assert Judged(claim(kind="tie", margin="1 cm", margin_reason="r"), "judged", comparison=far, margin=0.01,
                  family=4).plan_target == 0.01
