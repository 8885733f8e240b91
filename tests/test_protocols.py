"""Seed protocols (protocols/<name>.yaml): each applies to the shipped params, passes every params check,
sets what its seed set, and one runs end to end through `dvc exp run` into the seed's table layout."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
import yaml
from conftest import ROOT, dvc_checkout, run

from posereg.errors import PoseregError
from posereg.protocols import available, check, experiment_command, load_protocol, overrides
from posereg.published import load_published

POSENET_ROWS = {"posenet", "posenet_bn", "posenet_bn_scaled_l2", "posenet_bn_l1", "posenet_bn_scaled_l1",
                "posenet_bn_large", "posenet_bn_l1_large", "posenet_bn_nodropout"}


@pytest.mark.parametrize("name", ["seed000", "seed001", "seed002", "seed002_norb"])
@pytest.mark.parametrize("paper", [False, True])
def test_each_protocol_applies_and_passes_the_params_checks(name, paper):
    protocol = load_protocol(ROOT, name)
    published = {t["table"] for t in load_published() if t["seed"] == protocol["seed"]}
    assert protocol["tables"] and set(protocol["tables"]) <= published, set(protocol["tables"]) - published
    params = check(ROOT / "params.yaml", overrides(protocol, paper))
    assert params != yaml.safe_load((ROOT / "params.yaml").read_text())


def test_the_protocols_set_what_their_seeds_set():
    seed000 = check(ROOT / "params.yaml", overrides(load_protocol(ROOT, "seed000")))
    assert set(seed000["models"]) == POSENET_ROWS
    assert (seed000["standardize"]["method"], seed000["train"]["target"], seed000["evaluate"]["angle_error"]) == (
        "none", "euler_xyz_deg", "euler")
    assert seed000["capture"]["source"] == "synthetic_ultrasound"
    seed001 = check(ROOT / "params.yaml", overrides(load_protocol(ROOT, "seed001")))
    assert set(seed001["models"]) == {"posenet", "posenet_bn", "contextualnet", "spaceynet_v1", "spaceynet_v2"}
    assert (seed001["train"]["lr_schedule"], seed001["train"]["lr"], seed001["capture"]["trajectory"]) == (
        "time", 0.00146, "robot")
    seed002 = check(ROOT / "params.yaml", overrides(load_protocol(ROOT, "seed002"), paper=True))
    assert seed002["loss"] == "posenet" and seed002["models"]["emposecap"]["lr_steps"] == [
        [250, 0.001], [100, 0.0001], [100, 0.00005]]  # 5e-05 as DVC writes it back is a float, not a string
    assert seed002["models"]["posecap"]["random_crop"] == 8
    # Table 4.5: Caps-Pos-Net and Caps-Ori-Net trained apart with their own beta and best epochs, scored as one
    assert [(seed002["models"][v]["part"], seed002["models"][v]["beta"], seed002["models"][v]["epochs"])
            for v in ("caps_pos", "caps_ori")] == [("position", 0.0, 320), ("rotation", 500.0, 860)]
    assert seed002["combine"] == {"posecap_split": {"position": "caps_pos", "rotation": "caps_ori"}}
    assert seed001["models"]["spaceynet_v2"]["sequence_window"] == 3
    norb = check(ROOT / "params.yaml", overrides(load_protocol(ROOT, "seed002_norb")))
    assert (norb["capture"]["source"], norb["train"]["target"], norb["loss"]) == (
        "synthetic_turntable", "azimuth_elevation_deg", "l2")
    assert norb["models"]["posecap"]["output_scale"] == [360, 90, 1, 1, 1, 1, 1]


@pytest.mark.parametrize("name, setting", [("seed000", "ultrasound"), ("seed001", "robot"), ("seed002", "handheld"),
                                           ("seed002_norb", "turntable")])
def test_each_protocol_trains_three_seeds_in_its_theses_setting(name, setting):
    from posereg.claims import parse_claims, read_claims, setting_of

    params = check(ROOT / "params.yaml", overrides(load_protocol(ROOT, name)))
    assert len(params["seeds"]) >= 3  # a claim between trained methods needs seeds for a verdict
    assert setting_of(params["capture"]) == setting
    methods = set(params["models"]) | set(params["combine"]) | set(params["report"]["baselines"])
    own = [c for c in parse_claims(read_claims("seeds"), methods | {
        m for e in read_claims("seeds") for m in (e["a"], e["b"])}) if setting in c.settings]
    judged_here = [c for c in own if {c.a, c.b} <= methods]
    assert len(judged_here) >= 3, [c.name for c in own]


def test_a_bad_override_or_name_is_one_line_and_changes_nothing():
    before = (ROOT / "params.yaml").read_bytes()
    with pytest.raises(PoseregError, match=r"does not apply to .*params.yaml: Could not override 'train.lr_schedul'"):
        check(ROOT / "params.yaml", ["train.lr_schedul=none"])
    with pytest.raises(PoseregError, match=r"models.posenet.lr_schedule: expected one of"):
        check(ROOT / "params.yaml", ["train.lr_schedule=nonee"])
    with pytest.raises(PoseregError, match=r"report.visualize\[0\].variant: expected one of"):
        check(ROOT / "params.yaml", ["~models.posenet_bn"])
    with pytest.raises(PoseregError, match=r"protocol 'seed009': no .*seed009.yaml; expected one of \['seed000'"):
        load_protocol(ROOT, "seed009")
    assert (ROOT / "params.yaml").read_bytes() == before
    assert available(ROOT) == ["seed000", "seed001", "seed002", "seed002_norb"]


def test_the_command_line_checks_and_prints_the_experiment():
    proc = subprocess.run([sys.executable, "-m", "posereg", "protocol", "seed000", "--dry-run", "-S", "train.epochs=3"],
                          cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.startswith("dvc exp run -n seed000 -S 'seeds=[0,1,2]' -S capture.source=synthetic_ultrasound")
    assert proc.stdout.rstrip().endswith("-S train.epochs=3")
    assert experiment_command("x", ["a=1", "~b"]) == ["dvc", "exp", "run", "-n", "x", "-S", "a=1", "-S", "~b"]
    bad = subprocess.run([sys.executable, "-m", "posereg", "protocol", "seed000", "--dry-run", "-S", "nokey=1"],
                         cwd=ROOT, capture_output=True, text=True)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "nokey" in bad.stderr


def test_seed000_runs_through_dvc_exp_run_into_its_tables(tmp_path):
    """The protocol on a tiny forearm_1axis capture (Table 4.2's data): the eight rows, raw cm and Euler degrees."""
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    params["capture"]["ultrasound"].update(frames=16)
    params["image"].update(resize="square", size=40)
    params["train"].update(epochs=1, batch_size=4, image_size=32)
    params["report"].update(visualize_steps=2)
    repo = dvc_checkout(tmp_path / "repo", params)
    tiny = ["capture.preset=forearm_1axis", "models.posenet_bn_large.image_size=32",
            "models.posenet_bn_l1_large.image_size=32"]
    out = run([sys.executable, "-m", "posereg", "protocol", "seed000", *[a for s in tiny for a in ("-S", s)]], repo).stdout
    assert "Running stage 'report'" in out
    assert run(["dvc", "exp", "list", "--name-only"], repo).stdout.split() == ["seed000"]
    # raw cm; y and z move by tracker noise only (under 5 % of x's spread): flagged and centred
    stats = json.loads((repo / "data/standardized/stats.json").read_text())
    assert stats["mean"][0] == 0.0 and stats["std"] == [1.0] * 3 and stats["zero_spread"] == [False, True, True]
    summary = json.loads((repo / "results/variants.json").read_text())
    assert set(summary) == POSENET_ROWS
    for variant in POSENET_ROWS:
        assert json.loads((repo / f"data/variants/{variant}.json").read_text())["train"]["target"] == "euler_xyz_deg"
    report = (repo / "reports/report.md").read_text()
    table = report[report.index("**Seed 000, Table 4.2**"):].split("\n\n")[1].splitlines()
    assert "our % within_1cm_10deg_euler" in table[0] or "our % within_1cm_10deg" in table[0], table[0]
    metrics = json.loads((repo / "reports/metrics.json").read_text())
    assert any(k.endswith("_euler") for k in metrics["posenet_bn"]), sorted(metrics["posenet_bn"])
    assert metrics["posenet_bn"]["seeds"] == 3
    # the thesis's claims are judged (or say why not) in its own setting, ultrasound; Sattler's are outside it
    claims = report[report.index("## Claims"):report.index("## Published")]
    own, outside = claims.split("**Outside the thesis's setting**")
    assert "posenet_bn better than posenet" in own and "retrieve no worse than posenet_bn" in outside
