"""The report's judgements on planted results: the learning audit against chance, and the claims table."""

from __future__ import annotations

import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from conftest import BASE
from posereg.claims import Context
from posereg.report import ChanceRule, Method, claims_table, learning_audit, summary_section
from posereg.report.conclusion import learning_sentence
from posereg.text import fmt
from posereg.settings import Report

BASELINES = ["mean", "localize", "retrieve"]  # params.yaml's report.baselines
RULE = ChanceRule(factor=0.5, min_rotation_deg=2.0, min_position=0.0)  # params.yaml's report.chance_*


def not_learned(status: dict[str, str]) -> list[str]:
    return [name for name, s in status.items() if s == "not learned"]


def run_claims(claims: list[dict], methods: list[Method], trained: set[str] | None = None, **context):
    ctx = Context("handheld", {m.name for m in methods if m.kind == "variant"} if trained is None else trained,
                  units="m", alpha=0.05, **context)
    return claims_table(claims, methods, {"source": "synthetic_room", "trajectory": "handheld"}, ctx)


def method(name: str, pos: float, rot: float, kind: str = "variant", n: int = 40, seed: int = 0) -> Method:
    rng = np.random.default_rng(seed)
    pos_err, rot_err = pos * rng.uniform(0.5, 1.5, n), rot * rng.uniform(0.5, 1.5, n)
    table = pd.DataFrame({"image": [f"{i:03d}.png" for i in range(n)], "position_error": pos_err,
                          "rotation_error_deg": rot_err})
    metrics = {"position_error_median": float(np.median(pos_err)), "rotation_error_deg_median": float(np.median(rot_err))}
    curves = {"train/loss": pd.DataFrame({"step": [0, 1], "train/loss": [4.0, 1.0]})}
    return Method(name, metrics, table, kind, curves, {"steps": 20, "epochs_run": 2})


def test_the_chance_rule_is_the_report_settings():
    assert ChanceRule.of(Report.of(BASE)) == RULE
    assert ChanceRule.of(Report.of(BASE), {"position_median": 0.1}).label_error == {"position_median": 0.1}


def test_a_variant_above_half_of_chance_is_flagged():
    rule = RULE
    methods = [method("good", 0.2, 5.0), method("rot_only", 0.2, 20.0), method("mean", 1.0, 30.0, "baseline")]
    table, status = learning_audit(methods, rule)
    assert not_learned(status) == ["rot_only"] and status["good"] == "learned"
    assert "**not 2x better than chance**" in table and table.count("| learned |") == 1
    sentence = learning_sentence(methods, rule, status)
    assert "1 of 2 variants did not learn" in sentence and "`rot_only`" in sentence


def test_rotation_is_not_judged_where_chance_does_not_turn():
    # a translation-only capture: chance's median rotation error is 1 degree, nothing to learn there
    rule = RULE
    methods = [method("v", 0.2, 3.0), method("mean", 1.0, 1.0, "baseline")]
    table, status = learning_audit(methods, rule)
    assert status == {"v": "learned"} and rule.ratios(methods[0], methods[1])[1] is None
    # shown all the same, in parentheses: this variant is 3x worse than the constant on that part
    assert rule.shown(methods[0], methods[1]) == [pytest.approx(0.2), "(3)"]
    row = next(line for line in table.splitlines() if line.startswith("| v |"))
    ratio, rotation = row.split(" | ")[6:8]
    assert ratio.startswith(fmt(rule.ratios(methods[0], methods[1])[0]) + " [") and rotation.startswith("(")
    assert row.endswith("| learned |")
    lines = summary_section(methods, "m", rule, BASELINES)
    median = fmt(methods[1].metrics["rotation_error_deg_median"])
    assert any(line.startswith(f"- Rotation is not judged on this capture: chance's median ({median} deg) is at or "
                               "under the audit's floor (2 deg)") for line in lines)
    assert not any(line.startswith("- Position is not judged") for line in lines)


def test_the_summary_sets_the_listed_baselines_beside_the_best_variant():
    from posereg.report import summary_columns

    assert summary_columns(["mean", "localize", "retrieve"]) == ["mean", "retrieve", "localize"]
    methods = [method("v", 0.2, 3.0), method("mean", 1.0, 30.0, "baseline"), method("localize", 0.1, 1.0, "baseline")]
    lines = summary_section(methods, "m", RULE, ["localize", "mean"])
    header = lines[0].splitlines()[0]  # each column the baseline's label in posereg.baselines.BASELINES
    assert header == "| headline | lowest of 1 variants (picked after the fact) | chance (mean) | localize |"
    assert lines[0].splitlines()[2].endswith(f"| {fmt(methods[2].metrics['position_error_median'])} |")
    from posereg.report.conclusion import Headline

    lead = Headline(methods[0], "in advance")  # report.headline names a variant: its column comes first
    lines = summary_section(methods, "m", RULE, ["localize", "mean"], lead=lead)
    assert lines[0].splitlines()[0].startswith("| headline | headline variant (fixed in advance) | lowest of 1 ")
    v = fmt(methods[0].metrics["position_error_median"])
    assert lines[0].splitlines()[2].startswith(f"| median position error (m) | v: {v} | v: {v} |")


def test_a_part_is_not_judged_where_even_the_true_poses_would_fail_against_noisy_labels():
    # a rotation-only sweep under tracker noise: chance's median position error (0.15 cm) is the noise
    # itself (0.15 cm), so no predictor can reach half of it; the rotation (40 deg) still counts
    chance = method("mean", 0.15, 40.0, "baseline")
    v = method("v", 0.14, 5.0)
    noisy = replace(RULE, label_error={"position_median": 0.15, "rotation_median_deg": 0.88})
    assert noisy.floor("position") == pytest.approx(0.30) and noisy.floor("rotation") == pytest.approx(2.0)
    assert noisy.ratios(v, chance) == (None, pytest.approx(v.metrics["rotation_error_deg_median"] / chance.metrics[
        "rotation_error_deg_median"]))
    assert not_learned(learning_audit([v, chance], noisy)[1]) == []
    assert not_learned(learning_audit([v, chance], RULE)[1]) == ["v"]  # without the labels' error


def test_a_variant_with_no_part_judged_is_not_judged_never_learned():
    # bug 4: chance below both floors (a capture that neither moves nor turns beyond the labels' noise):
    # a variant 5000x worse than chance was "learned" (all() over two Nones)
    chance = method("mean", 0.1, 1.0, "baseline")
    awful = method("awful", 500.0, 5000.0)
    rule = replace(RULE, min_position=0.5)
    table, status = learning_audit([awful, chance], rule)
    assert status == {"awful": "not judged"} and "| learned |" not in table
    sentence = learning_sentence([awful, chance], rule, status)
    assert "Learning not judged for awful" in sentence and "All " not in sentence


def test_the_audit_ratio_has_its_interval_and_the_difference_to_retrieval():
    chance, retrieval = method("mean", 1.0, 30.0, "baseline", seed=1), method("retrieve", 0.3, 8.0, "baseline", seed=2)
    v = method("v", 0.2, 5.0, seed=3)
    table, _ = learning_audit([v, chance, retrieval], RULE)
    row = next(line for line in table.splitlines() if line.startswith("| v |")).split(" | ")
    low, high = (float(x) for x in row[6].split("[")[1].rstrip("]").split(", "))
    assert low < float(row[6].split(" ")[0]) < high
    diff = np.median(v.predictions["position_error"]) - np.median(retrieval.predictions["position_error"])
    assert row[8].startswith(fmt(diff) + " [")


def test_a_variant_trained_on_one_part_is_judged_on_that_part_only():
    # Caps-Pos-Net alone keeps the mean rotation (ratio 1), Caps-Ori-Net the mean position
    rule = RULE
    caps_pos, caps_ori = method("caps_pos", 0.2, 30.0), method("caps_ori", 1.0, 5.0)
    caps_pos.part, caps_ori.part = "position", "rotation"
    bad_pos = method("bad_pos", 0.8, 5.0)
    bad_pos.part = "position"
    chance = method("mean", 1.0, 30.0, "baseline")
    table, status = learning_audit([caps_pos, caps_ori, bad_pos, chance], rule)
    assert not_learned(status) == ["bad_pos"]
    assert rule.ratios(caps_pos, chance)[1] is None and rule.ratios(caps_ori, chance)[0] is None
    assert rule.shown(caps_pos, chance)[1] is None  # a part it was not trained on is not shown at all


def test_without_the_chance_baseline_learning_is_not_judged():
    table, status = learning_audit([method("v", 0.2, 3.0)], RULE)
    assert status == {} and "cannot be judged" in table


def test_claims_are_judged_paired_and_skipped_when_a_method_is_absent():
    methods = [method("a", 0.2, 5.0, seed=1), method("b", 1.0, 5.0, seed=2), method("c", 0.5, 5.0)]
    claims = [
        {"a": "a", "b": "b", "metric": "position_error_median", "source": "000 Table 3.2", "statement": "a wins"},
        {"a": "b", "b": "a", "metric": "position_error_median", "source": "000 Table 3.2", "statement": "b wins"},
        {"a": "a", "b": "gone", "metric": "position_error_median", "source": "x", "statement": "not run"},
    ]
    text, counts = run_claims(claims, methods, trained=set())  # as baselines: one run is the whole method
    assert counts == {"supported": 1, "reversed": 1}
    assert "Skipped (a method is not in this run): a vs gone." in text
    assert "p (Holm)" in text and "frames per independent image" in text
    text, counts = run_claims(claims, methods)  # trained, one seed each: descriptive, no verdict
    assert counts == {"descriptive": 2} and "**Descriptive only** (2 claims)" in text and "supported" not in text
    text, counts = run_claims(claims, methods, trained=set(), at_chance={"b"})  # b at chance: judged, and said
    assert counts == {"supported": 1, "reversed": 1}
    assert text.count("| a better than b (**b did not learn (Learning audit)**) |") == 1


def test_an_inconclusive_claim_names_what_a_longer_capture_of_its_source_is():
    methods = [method("a", 0.5, 5.0, seed=1), method("b", 0.5, 5.0, seed=2)]
    claims = [{"a": "a", "b": "b", "metric": "position_error_median", "source": "x", "statement": "a wins"}]
    for source, words in (("synthetic_ultrasound", "`capture.ultrasound.frames` and `capture.ultrasound.passes` "
                                                   "both times f at the same `train.epochs`"),
                          ("synthetic_room", "at most one loop of the room"), ("folder", "a longer recording")):
        text, counts = run_claims(claims, methods, trained=set(), source=source)
        assert counts == {"inconclusive": 1} and "**Inconclusive, and what would decide it**" in text
        assert words in text, source


def test_published_tables_print_with_our_numbers_beside_matching_rows():
    from posereg.report import published_section

    methods = [method("posenet_bn", 0.2, 5.0), method("mean", 1.0, 30.0, "baseline")]
    text = published_section(methods, {"source": "synthetic_room", "frames": 200, "units": "m"}, [])
    assert "**Ultrasound PoseNet thesis, Table 3.2**" in text and "**PoseCap thesis, Table 4.5**" in text
    row = next(line for line in text.splitlines() if line.startswith("| Batch Norm | posenet_bn |"))
    assert row.rstrip(" |").endswith(f"{methods[0].metrics['rotation_error_deg_median']:.4g}")
    # a protocol's run shows its own thesis's tables only
    own = published_section(methods, {"source": "synthetic_room", "frames": 200, "units": "m"}, [],
                            [("002_51661b95ac548bb7.txt", "Table 4.5")])
    assert re.findall(r"\*\*([^*]+) thesis, ([^*]+)\*\*", own) == [("PoseCap", "Table 4.5")]
    # a row the audit found not learned says so, and a table with ours ends on chance by the same measures
    flagged = published_section(methods, {"source": "synthetic_room", "frames": 200, "units": "m"}, [],
                                [("000_61db34d65fb79272.txt", "Table 3.2")], {"posenet_bn": "not learned"})
    rows = [line for line in flagged.splitlines() if line.startswith("| ")]
    assert any(r.startswith("| Batch Norm | posenet_bn (**not learned**: Learning audit) |") for r in rows)
    assert rows[-1].startswith("| chance, ours (no thesis row) | mean |")
    assert rows[-1].rstrip(" |").endswith(f"{methods[1].metrics['rotation_error_deg_median']:.4g}")


def write_run(folder, pos_err: np.ndarray, rot_err: np.ndarray) -> dict:
    """A results folder as evaluate writes it: predictions.csv with the errors, and its metrics.json."""
    from posereg import io
    from posereg.metrics import summarize

    n = len(pos_err)
    cols = {c: np.zeros(n) for c in ("pred_tx", "pred_ty", "pred_tz", "ref_tx", "ref_ty", "ref_tz",
                                     "pred_qx", "pred_qy", "pred_qz", "ref_qx", "ref_qy", "ref_qz")}
    table = pd.DataFrame({"image": [f"{i:03d}.png" for i in range(n)], **cols, "pred_qw": 1.0, "ref_qw": 1.0,
                          "position_error": pos_err, "rotation_error_deg": rot_err})
    metrics = summarize(pos_err, rot_err, [(0.25, None, "within_0.25m")])
    folder.mkdir(parents=True)
    io.write_results(folder, table, metrics)
    return metrics


def test_several_seeds_give_means_with_t_intervals_and_claims_over_seeds(tmp_path):
    from scipy import stats as sps

    from posereg.report import load_methods, seeds_table

    rng = np.random.default_rng(3)
    seeds, medians = [0, 1, 2], {}
    for name, level in (("good", 0.2), ("bad", 0.6)):
        for s in seeds:
            pos = level * (1 + 0.1 * s) * rng.uniform(0.5, 1.5, 30)
            medians.setdefault(name, []).append(write_run(tmp_path / "results/variants" / name / f"seed{s}", pos,
                                                          rng.uniform(1, 9, 30))["position_error_median"])
    write_run(tmp_path / "results" / "mean", rng.uniform(1, 2, 30), rng.uniform(20, 40, 30))
    methods = load_methods(tmp_path / "results", {"good": "posenet", "bad": "posecap"}, ["mean"], tmp_path / "dvclive",
                           seeds, [(0.25, None, "within_0.25m")])
    good = methods[0]
    assert good.seeds == seeds and len(good.runs) == 3 and good.arch == "posenet" and methods[2].kind == "baseline"
    m = np.array(medians["good"])
    low, high = sps.t.interval(0.95, 2, loc=m.mean(), scale=sps.sem(m))
    assert good.metrics["position_error_median"] == pytest.approx(m.mean())
    assert (good.metrics["position_error_median_t_low"], good.metrics["position_error_median_t_high"]) == (
        pytest.approx(low), pytest.approx(high))
    table = seeds_table(methods, ["position_error_median"])
    assert f"| good | 3 | {fmt(m.mean())} [{fmt(low)}, {fmt(high)}] |" in table and "| mean |" not in table
    lines = summary_section(methods, "m", RULE, BASELINES)
    assert any("3 training seeds" in line for line in lines)
    claims = [{"a": "good", "b": "bad", "metric": "position_error_median", "source": "x", "statement": "good wins"}]
    text, counts = run_claims(claims, methods)
    assert counts == {"supported": 1} and "**Judged** (1 claims" in text


def test_a_baseline_that_does_not_apply_is_named_not_scored(tmp_path):
    from posereg import io
    from posereg.report import load_methods, not_applicable

    rng = np.random.default_rng(0)
    write_run(tmp_path / "results/variants/v/seed0", rng.uniform(0, 1, 8), rng.uniform(0, 9, 8))
    write_run(tmp_path / "results/mean", rng.uniform(1, 2, 8), rng.uniform(20, 40, 8))
    metrics = write_run(tmp_path / "results/localize", np.full(8, np.inf), np.full(8, np.inf))
    io.write_json({**metrics, "applicable": False, "note": "no pinhole camera"}, tmp_path / "results/localize/metrics.json")
    baselines = ["mean", "localize"]
    methods = load_methods(tmp_path / "results", {"v": "posenet"}, baselines, tmp_path / "dvclive", [0], [])
    assert [m.name for m in methods] == ["v", "mean"]
    skipped = not_applicable(tmp_path / "results", baselines)
    assert skipped == {"localize": "no pinhole camera"}
    lines = summary_section(methods, "m", RULE, baselines, skipped)
    rows = lines[0].splitlines()[2:]  # the headline table: its localize column
    assert len(rows) == 2 and all(row.endswith("| not applicable |") for row in rows)
    assert "- `localize` is not applicable here: no pinhole camera." in lines


def test_seeds_of_one_variant_must_share_the_test_images(tmp_path):
    from posereg.errors import PoseregError
    from posereg.report import load_methods

    write_run(tmp_path / "results/variants/v/seed0", np.ones(5), np.ones(5))
    write_run(tmp_path / "results/variants/v/seed1", np.ones(6), np.ones(6))
    with pytest.raises(PoseregError, match="seed1/predictions.csv: not the test images"):
        load_methods(tmp_path / "results", {"v": "posenet"}, [], tmp_path / "dvclive", [0, 1], [])


def pipeline_at(tmp_path, params: dict):
    """This repository's dvc.yaml under other params: what DVC would run with them."""
    import shutil

    import yaml

    shutil.copy(Path(__file__).resolve().parents[1] / "dvc.yaml", tmp_path / "dvc.yaml")
    (tmp_path / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    return tmp_path


def test_the_dag_expands_every_variant_and_seed(tmp_path):
    from posereg.report import grouped_dag, read_dag

    dag = read_dag(pipeline_at(tmp_path, {"models": {"posenet": {}, "posecap": {}}, "seeds": [0, 4]}))
    # DVC's matrix order (variant, then seed), its names as in dvc.lock
    assert [n for n in dag.stages if n.startswith("train@")] == ["train@posenet-0", "train@posenet-4", "train@posecap-0",
                                                                 "train@posecap-4"]
    assert {("variants", "train@posecap-4"), ("train@posecap-4", "evaluate"), ("evaluate", "report")} <= set(dag.edges)
    assert ("train@posecap-4", "train@posecap-0") not in dag.edges and ("sources", "sources") not in dag.edges
    drawn = grouped_dag(dag)  # the drawing: the matrix's four entries in one node
    assert [n for n in drawn.stages if n.startswith("train")] == ["train × 4"]
    assert len(drawn.stages) == len(dag.stages) - 3
    assert {("variants", "train × 4"), ("train × 4", "evaluate")} <= set(drawn.edges)


def test_a_pipeline_dvc_cannot_resolve_is_one_clear_error(tmp_path):
    from posereg.errors import PoseregError
    from posereg.report import read_dag

    root = pipeline_at(tmp_path, {"seeds": [0]})  # no models: the train matrix has nothing to expand
    with pytest.raises(PoseregError, match=r"dvc.yaml: DVC cannot read the pipeline .*models"):
        read_dag(root)


@pytest.mark.parametrize("seeds", [None, [], [0, 0], [-1], ["0"], 3, [True]])
def test_bad_seeds_are_refused_with_the_param_named(seeds):
    from posereg.errors import PoseregError
    from posereg.params import read_seeds

    params = {} if seeds is None else {"seeds": seeds}
    with pytest.raises(PoseregError, match="seeds"):
        read_seeds(params)
    assert read_seeds({"seeds": [3, 0]}) == [3, 0]


def test_lineage_lists_only_the_stages_of_this_runs_dag(tmp_path):
    import yaml

    from posereg.report import lineage

    root = pipeline_at(tmp_path, {"models": {"kept": {}}, "seeds": [0]})
    entry = {"cmd": "python stages/train.py", "deps": [{"path": "data/split/train.csv", "hash": "md5", "md5": "abc",
                                                        "size": 1}]}
    lock = {"schema": "2.0", "stages": {name: entry for name in ("train@kept-0", "train@removed-0", "train@kept-7")}}
    (root / "dvc.lock").write_text(yaml.safe_dump(lock))
    text = lineage(root, [], fig_dir=tmp_path)
    assert "| train@kept-0 | `data/split/train.csv` | `abc` |" in text
    assert "train@removed-0" not in text and "train@kept-7" not in text
    assert "(figures/dag.png)" in text and (tmp_path / "dag.png").read_bytes().startswith(b"\x89PNG")
    assert "mermaid" not in text and "-->" not in text
    fallback = lineage(root, [])  # without a figures folder: each stage with the stages it runs after
    assert "| stage | runs after |" in fallback and "| evaluate | " in fallback and "train@kept-0" in fallback.split(
        "| evaluate | ")[1].splitlines()[0]
