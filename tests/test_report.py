"""The report's judgements on planted results: the learning audit against chance, and the claims table."""

from __future__ import annotations

import numpy as np
import pandas as pd

from posereg.report import ChanceRule, Method, claims_table, learning_audit, summary_section


def method(name: str, pos: float, rot: float, kind: str = "variant", n: int = 40, seed: int = 0) -> Method:
    rng = np.random.default_rng(seed)
    pos_err, rot_err = pos * rng.uniform(0.5, 1.5, n), rot * rng.uniform(0.5, 1.5, n)
    table = pd.DataFrame({"image": [f"{i:03d}.png" for i in range(n)], "position_error": pos_err,
                          "rotation_error_deg": rot_err})
    metrics = {"position_error_median": float(np.median(pos_err)), "rotation_error_deg_median": float(np.median(rot_err))}
    curves = {"train/loss": pd.DataFrame({"step": [0, 1], "train/loss": [4.0, 1.0]})}
    return Method(name, metrics, table, kind, curves, {"steps": 20, "epochs_run": 2})


def test_a_variant_above_half_of_chance_is_flagged():
    rule = ChanceRule(factor=0.5, min_rotation_deg=2.0)
    methods = [method("good", 0.2, 5.0), method("rot_only", 0.2, 20.0), method("mean", 1.0, 30.0, "baseline")]
    table, flagged = learning_audit(methods, rule)
    assert flagged == ["rot_only"]
    assert "**not 2x better than chance**" in table and table.count("learned") == 1
    lines = summary_section(methods, "m", rule, flagged, {})
    assert any("1 of 2 variants did not learn" in line and "rot_only" in line for line in lines)


def test_rotation_is_not_judged_where_chance_does_not_turn():
    # a translation-only capture: chance's median rotation error is 1 degree, nothing to learn there
    rule = ChanceRule(factor=0.5, min_rotation_deg=2.0)
    methods = [method("v", 0.2, 3.0), method("mean", 1.0, 1.0, "baseline")]
    table, flagged = learning_audit(methods, rule)
    assert flagged == [] and rule.ratios(methods[0], methods[1])[1] is None


def test_without_the_chance_baseline_learning_is_not_judged():
    table, flagged = learning_audit([method("v", 0.2, 3.0)], ChanceRule())
    assert flagged == [] and "cannot be judged" in table


def test_claims_are_judged_paired_and_skipped_when_a_method_is_absent():
    methods = [method("a", 0.2, 5.0, seed=1), method("b", 1.0, 5.0, seed=2), method("c", 0.5, 5.0)]
    params = {"report": {"claims": [
        {"a": "a", "b": "b", "metric": "position_error_median", "source": "000 Table 3.2", "statement": "a wins"},
        {"a": "b", "b": "a", "metric": "position_error_median", "source": "000 Table 3.2", "statement": "b wins"},
        {"a": "a", "b": "gone", "metric": "position_error_median", "source": "x", "statement": "not run"},
    ]}}
    text, counts = claims_table(params, methods)
    assert counts == {"supported": 1, "reversed": 1}
    assert "Skipped (a method is not in this run): a vs gone." in text


def test_published_tables_print_with_our_numbers_beside_matching_rows():
    from posereg.report import published_section

    methods = [method("posenet_bn", 0.2, 5.0), method("mean", 1.0, 30.0, "baseline")]
    text = published_section(methods, {"source": "synthetic_room", "frames": 200, "units": "m"}, [])
    assert "**Seed 000, Table 3.2**" in text and "**Seed 002, Table 4.5**" in text
    row = next(line for line in text.splitlines() if line.startswith("| Batch Norm | posenet_bn |"))
    assert row.rstrip(" |").endswith(f"{methods[0].metrics['rotation_error_deg_median']:.4g}")
