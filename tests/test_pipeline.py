"""End to end: `dvc repro` in a temporary git repository on a tiny params override."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from conftest import ROOT, dvc_checkout, run

from posereg import io


def tiny_params() -> dict:
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    params["capture"]["room"].update(frames=16, width=160, height=120)
    params["image"].update(resize="shorter", size=120)
    params["sfm"]["max_mapped_frames"] = 12  # the other 4 frames localised in the model of these
    params["train"].update(epochs=1, batch_size=4, image_size=64)
    # one variant of each family keeps the run short; every default variant is its own stage the same way
    keep = ["posenet", "posenet_bn", "posenet_bn_l1", "contextualnet", "spaceynet_v1", "posecap", "emposecap"]
    params["models"] = {k: {o: v for o, v in params["models"][k].items() if o != "epochs"} for k in keep}
    # the PoseCap thesis Table 4.5: Caps-Pos-Net and Caps-Ori-Net in their own train stages, joined by evaluate
    split = {o: v for o, v in params["models"]["posecap"].items() if o != "epochs"} | {"arch": "posecap_split"}
    params["models"] |= {"caps_pos": split | {"part": "position", "beta": 0.0},
                         "caps_ori": split | {"part": "rotation", "beta": 500.0}}
    params["combine"] = {"caps_both": {"position": "caps_pos", "rotation": "caps_ori"}}
    params["report"]["visualize"] = [v for v in params["report"]["visualize"] if v["variant"] in keep]
    params["report"]["visualize_steps"] = 4
    return params


@pytest.fixture(scope="module")
def repo(tmp_path_factory) -> Path:
    dest = dvc_checkout(tmp_path_factory.mktemp("pipeline") / "repo", tiny_params())
    # as make repro runs it: independent stages two at a time (test_repro_force_is_byte_identical re-runs some
    # one at a time and compares the bytes)
    run([sys.executable, "-m", "posereg", "repro", "--jobs", "2"], dest)
    return dest


def test_repro_writes_real_outputs(repo):
    sfm = json.loads((repo / "data/labels/sfm.json").read_text())
    assert sfm["total"] == 16 and sfm["mapped"] == 12
    assert sfm["registered"] >= 0.8 * 16
    assert sfm["label_error"]["position_rmse"] < 0.2
    assert sfm["label_error"]["localised_position_median"] < 0.2  # the 4 localised frames' own
    split = json.loads((repo / "data/split/split.json").read_text())
    assert split["extent"] > 0 and 0 < split["nearest_train_position_median"] < split["extent"]
    params = yaml.safe_load((repo / "params.yaml").read_text())
    for variant in params["models"]:
        metrics = json.loads((repo / "results/variants" / variant / "seed0" / "metrics.json").read_text())
        assert metrics["count"] == json.loads((repo / "data/split/split.json").read_text())["test"]
        assert math.isfinite(metrics["position_error_median"]) and math.isfinite(metrics["rotation_error_deg_median"])
        ckpt = __import__("torch").load(repo / "models" / variant / "seed0" / "model.pt", weights_only=True)
        assert ckpt["variant"] == variant and len(ckpt["state_dict"]) > 4
    both, pos, rot = (io.read_table(repo / "results/variants" / v / "seed0/predictions.csv")
                      for v in ("caps_both", "caps_pos", "caps_ori"))
    assert both[io.PRED_POSITION].equals(pos[io.PRED_POSITION]) and both[io.PRED_QUATERNION].equals(rot[io.PRED_QUATERNION])
    assert both["position_error"].equals(pos["position_error"])
    assert json.loads((repo / "results/variants.json").read_text())["caps_both"]["seed0"]["count"] == len(both)
    report = (repo / "reports/report.md").read_text()
    assert all(f"| {v} |" in report for v in [*params["models"], "caps_both"])


def test_repro_is_then_up_to_date(repo):
    status = run(["dvc", "status"], repo).stdout
    assert "up to date" in status, status
    again = run(["dvc", "repro"], repo).stdout
    assert "Running stage" not in again, again


def test_a_code_edit_reruns_exactly_the_stages_importing_it(repo):
    """The sources stage's manifests: an edit of one module re-runs the stages whose scripts import it."""
    edited = "src/posereg/baselines/retrieval.py"
    with open(repo / edited, "a") as f:
        f.write("\n# an edit that changes no behaviour\n")
    run(["git", "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qam", "edit"], repo)
    manifests = {p.stem: json.loads(p.read_text()) for p in (repo / "data/sources").glob("*.json")}
    importers = {name for name, m in manifests.items() if edited in m["files"]}
    assert importers and "train" not in importers and "capture" not in importers, importers
    out = run(["dvc", "repro"], repo).stdout
    ran = {line.split("'")[1] for line in out.splitlines() if line.startswith("Running stage")}
    spec = yaml.safe_load((repo / "dvc.yaml").read_text())["stages"]
    expected = {"sources"} | {name for name in importers if name in spec}
    assert ran == expected, (sorted(ran), sorted(expected))


def test_dag_shows_the_pipeline(repo):
    dag = run(["dvc", "dag", "--mermaid"], repo).stdout
    for stage in ("capture", "crop_resize", "sfm", "standardize", "split", "train@posenet-0", "train@posenet_bn-0",
                  "evaluate", "localize", "retrieve", "report"):
        assert stage in dag, stage


def test_predict_reproduces_a_row_of_predictions_csv(repo):
    import pandas as pd

    row = pd.read_csv(repo / "results/variants/posenet_bn/seed0/predictions.csv").iloc[0]
    out = run([sys.executable, "-m", "posereg", "predict", "--model", "models/posenet_bn/seed0/model.pt",
               f"data/frames/frames/{row['image']}"], repo).stdout
    pred = pd.read_csv(__import__("io").StringIO(out)).iloc[0]
    for c in ("tx", "ty", "tz", "qw", "qx", "qy", "qz"):
        assert pred[c] == pytest.approx(row[f"pred_{c}"], abs=1e-6), c


def test_localize_beats_every_regressor(repo):
    loc = json.loads((repo / "results/localize/metrics.json").read_text())
    for variant in yaml.safe_load((repo / "params.yaml").read_text())["models"]:
        reg = json.loads((repo / "results/variants" / variant / "seed0" / "metrics.json").read_text())
        assert loc["position_error_median"] < 0.2 * reg["position_error_median"], variant


def test_repro_force_is_byte_identical(repo):
    """Run late: SfM, two variants and both feature baselines re-run from scratch, one at a time, give the first
    run's bytes (made two stages at a time)."""
    folders = [repo / "results/variants" / v / "seed0" for v in ("posenet_bn", "spaceynet_v1")]
    folders += [repo / "results" / v for v in ("localize", "retrieve")]
    files = [f / name for f in folders for name in ("metrics.json", "predictions.csv")]
    files += [repo / "data/labels/poses.csv", repo / "models/posenet_bn/seed0/model.pt"]
    before = {p: p.read_bytes() for p in files}
    stages = ["sfm", *[f"train@{v}-0" for v in ("posenet_bn", "spaceynet_v1")], "evaluate", "localize", "retrieve"]
    run(["dvc", "repro", "--force", "--single-item", *stages], repo)
    for p in files:
        assert p.read_bytes() == before[p], f"{p.relative_to(repo)} changed between two dvc repro --force"


def test_the_report_page_fits_a_browser_window_and_opens_on_its_conclusion(repo):
    """Debian's Chromium (make browser), headless at 1400 x 900, as a reviewer opens reports/report.html."""
    from browser import chromium, page_facts

    if chromium() is None:
        pytest.skip("Chromium is not installed: `make browser` (Debian's chromium package) installs it")
    facts = page_facts(repo / "reports/report.html")
    assert facts["scrollWidth"] <= facts["innerWidth"] == 1400, facts["scrollWidth"]  # nothing wider than the window
    # the first screen holds the contents line and the whole generated conclusion
    assert facts["contentsBottom"] is not None and facts["contentsBottom"] <= facts["innerHeight"]
    assert facts["conclusionTop"] is not None and 0 < facts["conclusionBottom"] <= facts["innerHeight"], facts
    assert [f"#{a}" for a in facts["anchors"]] == facts["contentsLinks"]  # every section linked, every link lands
    text = facts["text"]
    assert "What was run." in text and "Headline. posenet_bn_l1 (fixed before the run" in text
    for raw in ("```", "flowchart", "-->", "|---", "**", "](", "!["):  # no markdown or mermaid left as text
        assert raw not in text, raw


def test_every_interval_the_report_prints_lies_inside_its_datas_range(repo):
    """reports/metrics.json, the intervals beside the report's numbers: each holds its estimate, a median's and a
    mean's lie between the smallest and largest error of the test images, a share's inside [0, 100] %."""
    summary = json.loads((repo / "reports/metrics.json").read_text())
    checked = 0
    for name, metrics in summary.items():
        variant = repo / "results/variants" / name / "seed0"
        table = pd.read_csv((variant if variant.is_dir() else repo / "results" / name) / "predictions.csv")
        for key, value in metrics.items():
            if not key.endswith("_ci_low") or value is None:
                continue
            stat = key.removesuffix("_ci_low")
            low, high, estimate = value, metrics[f"{stat}_ci_high"], metrics[stat]
            assert low <= estimate <= high, (name, stat, low, estimate, high)
            if stat.startswith("within_"):
                assert 0 <= low and high <= 100, (name, stat, low, high)
            elif stat.rsplit("_", 1)[0] in table.columns:
                errors = table[stat.rsplit("_", 1)[0]].to_numpy(float)
                errors = errors[np.isfinite(errors)]
                slack = 1e-9 * max(1.0, abs(errors.max()))  # metrics.json keeps 10 significant digits
                assert errors.min() - slack <= low and high <= errors.max() + slack, (name, stat, low, high)
            checked += 1
    assert checked >= 4 * len(summary), checked


EXP_SHOW_DROP = "/|^(models|results|dvclive)$"  # README "Params": dvc exp show --only-changed --drop '…'


def test_exp_run_loss_l1_reruns_only_training_and_after(repo):
    """Run last: it changes the workspace's params through an experiment. Two variants (one that
    takes the top-level loss, one that sets its own) keep it short; the others' stages stay as they are."""
    params = yaml.safe_load((repo / "params.yaml").read_text())
    params["models"] = {k: params["models"][k] for k in ("posenet_bn", "posenet_bn_l1")}
    params["combine"] = {}
    params["report"]["visualize"] = [v for v in params["report"]["visualize"] if v["variant"] in params["models"]]
    (repo / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    run(["dvc", "repro"], repo)  # the baseline the experiment is compared with: its dvc.lock committed, as on main
    run(["git", "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qam", "two variants"], repo)
    out = run(["dvc", "exp", "run", "-S", "loss=l1"], repo).stdout
    ran = {line.split("'")[1] for line in out.splitlines() if line.startswith("Running stage")}
    params = yaml.safe_load((repo / "params.yaml").read_text())
    expected = {f"train@{v}-0" for v in params["models"] if "loss" not in params["models"][v]} | {"evaluate"}
    assert expected <= ran and ran <= expected | {"sources", "variants", "report"}, sorted(ran)  # sources: the check
    assert "train@posenet_bn_l1-0" not in ran  # it sets its own loss: the top-level one is not its
    # the declared plots render, for the workspace and against the experiment: the error CDFs overlaid
    run(["dvc", "plots", "show", "-o", "plots_show"], repo)
    page = (repo / "plots_show/index.html").read_text()
    assert "train/loss" in page and "position error CDF" in page and '"title": "epoch"' in page.replace("'", '"')
    exp = run(["dvc", "exp", "list", "--name-only"], repo).stdout.split()[0]
    diff = json.loads(run(["dvc", "plots", "diff", exp, "--json"], repo).stdout)
    assert not diff.get("errors"), diff["errors"][:2]
    cdf = diff["data"]["position error CDF"]
    assert {"workspace", exp} <= {r for p in cdf for r in p.get("revisions", [])}, cdf
    # reports/headline.json is the one metrics file: the experiments compared at a glance
    show = run(["dvc", "exp", "show", "--csv"], repo).stdout
    header = show.splitlines()[0].split(",")
    assert "headline.position_median" in header and not any(h.startswith("posenet_bn.seed0") for h in header)
    assert len([line for line in show.splitlines()[1:] if line.strip()]) >= 2, show
    # the README's command: the changed params and headline numbers, the changed inputs' hashes dropped
    table = run(["dvc", "exp", "show", "--only-changed", "--drop", EXP_SHOW_DROP, "--md"], repo).stdout
    header = [c.strip() for c in table.splitlines()[0].strip("|").split("|")]
    assert "loss" in header and any(c.startswith("headline.") or c.startswith("best_") for c in header), header
    assert max(len(line) for line in table.splitlines()) <= 200, table
    assert f"--drop '{EXP_SHOW_DROP}'" in (ROOT / "README.md").read_text()


def method_metrics(repo: Path, name: str) -> dict:
    """A method's metrics.json: a variant's first seed (results/variants/<v>/seed0/), a baseline's own folder."""
    variant = repo / "results/variants" / name / "seed0"
    return json.loads((variant if variant.is_dir() else repo / "results" / name).joinpath("metrics.json").read_text())


def _table_after(text: str, marker: str) -> list[list[str]]:
    lines = text[text.index(marker):].split("\n")
    start = next(i for i, line in enumerate(lines) if line.startswith("|"))
    rows = []
    for line in lines[start:]:
        if not line.startswith("|"):
            break
        rows.append([c.strip() for c in line.strip().strip("|").split("|")])
    return [rows[0]] + rows[2:]


def test_report_numbers_match_the_metrics_files(repo):
    from posereg.report.tables import metric_words
    from posereg.text import fmt

    text = (repo / "reports/report.md").read_text()
    units = json.loads((repo / "data/raw/capture.json").read_text())["units"]
    header, *rows = _table_after(text, "## Results")
    assert len(rows) >= 2
    for row in rows:
        metrics = method_metrics(repo, row[0])
        words = {metric_words(k, units): k for k in metrics}  # each header in words names one metric key
        keys = ["count", "failed", *[words[h] for h in header[3:]]]
        assert row[1:] == [fmt(metrics[k]) for k in keys], row[0]
    header, *rows = _table_after(text, "Further metrics")  # a row per metric, a column per method
    methods = {name: method_metrics(repo, name) for name in header[1:]}
    words = {metric_words(k, units): k for m in methods.values() for k in m}
    assert len(rows) >= 4
    for row in rows:
        assert row[1:] == [fmt(m.get(words[row[0]])) for m in methods.values()], row[0]
    html = (repo / "reports/report.html").read_text()
    assert html.count("data:image/png;base64,") >= 5 and "src=\"figures/" not in html
    assert "(figures/dag.png)" in text and "| train@posenet_bn-0 |" in text  # the DAG drawn, every stage's inputs listed
    # the first section answers: best variant, chance and the baselines, and which variants did not learn
    assert text.index("## Summary") < text.index("## Learning audit") < text.index("## Dataset")
    chance = json.loads((repo / "results/mean/metrics.json").read_text())
    header, *rows = _table_after(text, "## Learning audit")
    params = yaml.safe_load((repo / "params.yaml").read_text())
    assert {r[0] for r in rows} == set(params["models"]) | set(params["combine"])
    for row in rows:
        metrics = method_metrics(repo, row[0])
        ratios = [metrics[k] / chance[k] for k in ("position_error_median", "rotation_error_deg_median")]
        cells = [fmt(r) for r in ratios]
        if chance["rotation_error_deg_median"] <= 2.0:  # shown in parentheses, not judged
            ratios[1], cells[1] = None, f"({cells[1]})"
        part = params["models"].get(row[0], {}).get("part")  # a part alone is judged on that part
        ratios = {"position": [ratios[0], None], "rotation": [None, ratios[1]]}.get(part, ratios)
        cells = {"position": [cells[0], fmt(None)], "rotation": [fmt(None), cells[1]]}.get(part, cells)
        for cell, expected in zip((row[header.index("median pos / chance [95 %]")],
                                   row[header.index("median rot / chance [95 %]")]), cells):
            # the ratio, then its interval (inside the parentheses of a part not judged)
            assert cell == expected or cell.startswith(expected.rstrip(")") + " ["), (row[0], cell, expected)
        counted = [r for r in ratios if r is not None]
        assert row[-1] == ("learned" if max(counted) <= 0.5 else "**not 2x better than chance**"), row[0]


def test_three_seeds_give_t_intervals_in_the_report(repo):
    """Run last: trains two more seeds of two variants, reports means over seeds with t-intervals.
    From the first run's params (the loss experiment before it changed the workspace's)."""
    params = tiny_params()
    params["models"] = {k: params["models"][k] for k in ("posecap", "emposecap")}
    params["report"]["headline"] = "posecap"
    params["combine"] = {}
    params["report"]["visualize"] = [v for v in params["report"]["visualize"] if v["variant"] in params["models"]]
    params["seeds"] = [0, 1, 2]
    (repo / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    out = run(["dvc", "repro"], repo).stdout
    ran = {line.split("'")[1] for line in out.splitlines() if line.startswith("Running stage")}
    assert ran == {f"train@{v}-{k}" for v in params["models"] for k in (1, 2)} | {"sources", "variants", "evaluate",
                                                                                  "report"}
    summary = json.loads((repo / "reports/metrics.json").read_text())
    for variant in params["models"]:
        per_seed = [json.loads((repo / f"results/variants/{variant}/seed{k}/metrics.json").read_text()) for k in (0, 1, 2)]
        got = summary[variant]
        assert got["seeds"] == 3
        medians = [m["position_error_median"] for m in per_seed]
        assert got["position_error_median"] == pytest.approx(sum(medians) / 3)
        assert got["position_error_median_t_low"] <= got["position_error_median"] <= got["position_error_median_t_high"]
    assert summary["mean"]["seeds"] == 1 and "position_error_median_t_low" not in summary["mean"]
    text = (repo / "reports/report.md").read_text()
    assert "3 training seeds" in text and "; seeds [" in text
    header, *rows = _table_after(text, "Across seeds")
    assert header[:2] == ["variant", "seeds"] and {r[0] for r in rows} == set(params["models"])
    claims = text[text.index("## Claims"):text.index("## Published")]
    # three seeds of both: the NORB claim is outside the room's setting, but it is compared and listed
    assert "posecap better than emposecap" in claims and "Outside the thesis's setting" in claims
