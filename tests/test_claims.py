"""Claims from params.yaml: validation, verdicts on planted predictions, the defaults and the published tables."""

from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from posereg.claims import Claim, evaluate_claim, parse_claims, read_claims
from posereg.errors import PoseregError
from posereg.published import load_published

METHODS = {
    "posenet", "posenet_bn", "posenet_bn_scaled_l2", "posenet_bn_l1", "posenet_bn_scaled_l1", "posenet_bn_large",
    "posenet_bn_l1_large", "posenet_bn_nodropout", "contextualnet", "spaceynet_v1", "spaceynet_v2", "posecap",
    "posecap_split", "emposecap", "mean", "retrieve", "localize",
}
SEEDS = Path("/work/shared/seeds")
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
    (got,) = parse_claims([{**GOOD, "margin": 0.5}], METHODS)
    assert got == Claim("posenet_bn", "posenet", "position_error_median", "000 Table 3.2", "BN beats LRN", 0.5)


@pytest.mark.parametrize("entry, message", [
    ({**GOOD, "a": "posenet_xl"}, r"report\.claims\[1\]\.a: expected one of"),
    ({**GOOD, "b": "posenet_bn"}, r"report\.claims\[1\]\.b: expected a method other than a"),
    ({**GOOD, "metric": "within_1cm"}, r"report\.claims\[1\]\.metric: expected one of"),
    ({**GOOD, "colour": "red"}, r"report\.claims\[1\]\.colour: unknown key"),
    ({k: v for k, v in GOOD.items() if k != "statement"}, r"report\.claims\[1\]\.statement: missing"),
    ({**GOOD, "source": ""}, r"report\.claims\[1\]\.source: expected a non-empty string"),
    ({**GOOD, "margin": -1}, r"report\.claims\[1\]\.margin: expected a number"),
    ("posenet_bn > posenet", r"report\.claims\[1\]: expected a mapping"),
])
def test_parse_claims_names_the_bad_key(entry, message):
    with pytest.raises(PoseregError, match=message):
        parse_claims([GOOD, entry], METHODS)


def test_parse_claims_wants_a_list():
    with pytest.raises(PoseregError, match=r"report\.claims: expected a list"):
        parse_claims(GOOD, METHODS)


def test_default_claims_parse_and_cite_a_seed():
    claims = parse_claims(read_claims("seeds"), METHODS)
    assert 12 <= len(claims) <= 24
    assert all(c.source[:3] in {"000", "001", "002"} for c in claims)
    assert all(c.statement.startswith(("Position", "Rotation")) for c in claims)  # which part of the pose
    pairs = {(c.a, c.b) for c in claims}
    assert {("posenet_bn", "posenet"), ("posenet_bn_l1", "posenet_bn"), ("spaceynet_v2", "spaceynet_v1"),
            ("posecap_split", "posecap"), ("posecap", "emposecap"), ("retrieve", "posenet_bn")} <= pairs


def test_planted_difference_over_images_is_supported():
    got = evaluate_claim(claim(), planted(n_seeds=1), n_resamples=500)
    assert got["test"] == "wilcoxon over images" and got["n_images"] == 120 and got["n_seeds"] == 1
    assert got["high"] < 0 and got["p_value"] < 1e-6 and got["verdict"] == "supported"
    swapped = evaluate_claim(claim(a="posenet", b="posenet_bn"), planted(n_seeds=1), n_resamples=500)
    assert swapped["verdict"] == "reversed"
    assert swapped["difference"] == pytest.approx(-got["difference"])


def test_planted_difference_over_seeds_uses_the_t_test():
    got = evaluate_claim(claim(), planted(n_seeds=3), n_resamples=300)
    assert got["test"] == "paired t over seeds" and got["n_seeds"] == 3
    assert got["verdict"] == "supported"
    assert got["over_images"]["high"] < 0
    # the per-seed difference of medians, recomputed by hand after joining on image
    predictions = planted(n_seeds=3)
    per_seed = [np.median(a["position_error"]) - np.median(b["position_error"])
                for a, b in zip(predictions["posenet_bn"], predictions["posenet"])]
    assert got["difference"] == pytest.approx(np.mean(per_seed))


def test_identical_methods_with_a_margin_are_not_supported():
    predictions = planted(n_seeds=1)
    predictions["posenet"] = [predictions["posenet_bn"][0].copy()]
    assert evaluate_claim(claim(margin=0.1), predictions, n_resamples=300)["verdict"] == "not supported"
    assert evaluate_claim(claim(), predictions, n_resamples=300)["verdict"] == "inconclusive"


def test_methods_tested_on_different_images_are_an_error():
    predictions = planted(n_seeds=1)
    other = predictions["posenet"][0].copy()
    other.loc[0, "image"] = "elsewhere.png"
    predictions["posenet"] = [other]
    with pytest.raises(PoseregError, match=r"different images \(1 only in posenet_bn, 1 only in posenet"):
        evaluate_claim(claim(), predictions)
    with pytest.raises(PoseregError, match="no predictions for 'posenet'"):
        evaluate_claim(claim(), {"posenet_bn": planted(1)["posenet_bn"]})


def test_published_tables_load_with_rows():
    tables = load_published()
    names = {(t["seed"][:3], t["table"]) for t in tables}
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


@pytest.mark.skipif(not SEEDS.is_dir(), reason="seed texts not on this machine")
def test_published_numbers_appear_in_their_seed_text():
    for t in load_published():
        if t["seed"].startswith("001"):  # OCR'd: decimal commas and lost points, listed in its notes
            continue
        text = (SEEDS / t["seed"]).read_text()
        for row in t["rows"]:
            for value in row["values"]:
                if value is not None:
                    assert f"{value:g}" in text, (t["table"], row["label"], value)


def test_report_claims_is_seeds_or_a_list():
    assert read_claims([GOOD]) == [GOOD]
    assert len(read_claims("seeds")) == 24
    with pytest.raises(PoseregError, match=r"report\.claims: expected 'seeds' or a list of claims, got 3"):
        read_claims(3)
