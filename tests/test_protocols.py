"""Thesis protocols (protocols/<name>.yaml): each applies to the shipped params, passes every params check,
states the thesis's settings with citations, gives a reason for every one this run departs from, refuses
a file that does not, and one runs end to end through `dvc exp run` into the thesis's table layout."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import sys

import pytest
import yaml
from conftest import ROOT, dvc_checkout, run

from posereg.errors import PoseregError
from posereg.training import resolve_variant
from posereg.protocols import (apply, available, compared_fields, experiment_command, load_protocol, plan,
                               resolved_variants, run_value, same, shadowed)
from posereg.published import load_published

NAMES = ["ultrasound_posenet", "spaceynet", "posecap", "posecap_norb"]
POSENET_ROWS = {"posenet", "posenet_bn", "posenet_bn_scaled_l2", "posenet_bn_l1", "posenet_bn_scaled_l1",
                "posenet_bn_large", "posenet_bn_l1_large", "posenet_bn_nodropout"}
PARAMS = ROOT / "params.yaml"


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("paper", [False, True])
def test_each_protocol_applies_and_every_departure_has_its_reason(name, paper):
    ready = plan(ROOT, name, PARAMS, paper)
    published = {t["table"] for t in load_published() if t["thesis"] == ready.protocol["thesis"]}
    assert ready.protocol["tables"] and set(ready.protocol["tables"]) <= published, set(ready.protocol["tables"]) - published
    assert ready.params["report"]["protocol"] == name
    assert [r.setting for r in ready.rows] == list(ready.protocol["thesis_settings"])
    for row in ready.rows:
        assert row.cite and (not row.departs or row.why), row
        if paper:  # the thesis's scale takes every thesis value but those the departures keep or replace
            departure = ready.protocol["departures"].get(row.setting, {})
            wanted = departure.get("paper", row.thesis)
            assert not row.departs or departure.get("keep") or same(wanted, row.run), row
    if paper:  # frames stored at the largest input any variant takes, not upsampled to it
        sides = [t["image_size"] + t["random_crop"] for t in _trains(ready.params)]
        assert ready.params["image"]["size"] >= max(sides)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("paper", [False, True])
def test_the_default_runs_epochs_never_change_a_protocols_run(name, paper, tmp_path):
    """A protocol was run and judged at its own training length: halving every epochs of params.yaml (the
    default run's budget) leaves each of its variants' resolved settings as they were."""
    params = yaml.safe_load(PARAMS.read_text())
    params["train"]["epochs"] = max(1, params["train"]["epochs"] // 2)
    for settings in params["models"].values():
        if "epochs" in settings:
            settings["epochs"] = max(1, settings["epochs"] // 2)
    halved = tmp_path / "params.yaml"
    halved.write_text(yaml.safe_dump(params, sort_keys=False))
    shipped = resolved_variants(plan(ROOT, name, PARAMS, paper).params)
    assert resolved_variants(plan(ROOT, name, halved, paper).params) == shipped


@pytest.mark.parametrize("name", NAMES)
def test_a_smoke_run_is_the_paper_scale_at_three_steps_and_one_seed(name):
    paper, smoke = plan(ROOT, name, PARAMS, paper=True), plan(ROOT, name, PARAMS, paper=True, smoke=True)
    assert smoke.params["seeds"] == [0] and all(t["max_steps"] == 3 for t in _trains(smoke.params))
    drop = {"seeds", "max_steps"}
    assert [{k: v for k, v in t.items() if k not in drop} for t in _trains(smoke.params)] == \
        [{k: v for k, v in t.items() if k not in drop} for t in _trains(paper.params)]  # the paper's sizes and batches
    assert smoke.params["capture"] == paper.params["capture"] and smoke.params["image"] == paper.params["image"]
    with pytest.raises(PoseregError, match="expected --paper"):
        plan(ROOT, name, PARAMS, smoke=True)


def _trains(params):
    return [vars(resolve_variant(params, v)[2]) for v in params["models"]]


def test_the_protocols_set_what_their_theses_set():
    ultrasound = plan(ROOT, "ultrasound_posenet", PARAMS).params
    assert set(ultrasound["models"]) == POSENET_ROWS
    assert (ultrasound["standardize"]["method"], ultrasound["train"]["target"], ultrasound["evaluate"]["angle_error"]) == (
        "none", "euler_xyz_deg", "euler")
    assert ultrasound["capture"]["source"] == "synthetic_ultrasound"
    # what Table 3.2 compares is the thesis's: every row at one rate, beta 1, the scaled rows' 1 / range as written
    rows = {v: vars(t) for v, t in zip(ultrasound["models"], [resolve_variant(ultrasound, v)[2] for v in ultrasound["models"]])}
    assert {(t["lr"], t["beta"], t["scaled_range_floor"]) for t in rows.values()} == {(0.001, 1.0, 0.0)}
    spaceynet = plan(ROOT, "spaceynet", PARAMS).params
    assert set(spaceynet["models"]) == {"posenet", "posenet_bn", "contextualnet", "spaceynet_v1", "spaceynet_v2"}
    assert (spaceynet["train"]["lr"], spaceynet["train"]["optimizer"], spaceynet["capture"]["room"]["trajectory"]) == (
        0.00146, "amsgrad", "robot")
    paper_spaceynet = plan(ROOT, "spaceynet", PARAMS, paper=True).params  # the thesis's own schedule and dropout at its scale
    paper_train = paper_spaceynet["train"]
    assert (paper_train["lr_schedule"], paper_train["lr_decay"], paper_train["patience"]) == ("time", 0.00000292, 30)
    assert paper_spaceynet["models"]["spaceynet_v2"]["partition_dropout"] == 0.3
    posecap_cpu = plan(ROOT, "posecap", PARAMS).params  # raw metres, each network's beta and x 100 (§4.1.2)
    assert posecap_cpu["standardize"]["method"] == "none"
    assert [posecap_cpu["models"][v]["beta"] for v in ("posenet", "posecap", "caps_pos", "caps_ori")] == [100, 1000, 0.0, 500.0]
    assert posecap_cpu["models"]["posecap"]["output_scale"] == [100, 100, 100, 1, 1, 1, 1]
    assert posecap_cpu["models"]["caps_pos"]["position_output_scale"] == 100
    posecap = plan(ROOT, "posecap", PARAMS, paper=True).params
    assert posecap["loss"] == "posenet"
    assert posecap["models"]["posecap"]["random_crop"] == 8
    # Table 4.5: Caps-Pos-Net and Caps-Ori-Net trained apart with their own beta and best epochs, scored as one
    assert [(posecap["models"][v]["part"], posecap["models"][v]["beta"], posecap["models"][v]["epochs"])
            for v in ("caps_pos", "caps_ori")] == [("position", 0.0, 320), ("rotation", 500.0, 860)]
    assert posecap["models"]["posecap"]["epochs"] == 1110  # Table 4.6, not Caps-Pos-Net's 320
    assert posecap["combine"] == {"posecap_split": {"position": "caps_pos", "rotation": "caps_ori"}}
    norb = plan(ROOT, "posecap_norb", PARAMS, paper=True).params
    assert (norb["capture"]["source"], norb["train"]["target"], norb["loss"]) == (
        "synthetic_turntable", "azimuth_elevation_deg", "l2")
    assert norb["models"]["posecap"]["output_scale"] == [360, 90, 1, 1, 1, 1, 1]
    assert norb["models"]["emposecap"]["lr_steps"] == [[250, 0.001], [100, 0.0001], [100, 0.00005]]


@pytest.mark.parametrize("name, setting", [("ultrasound_posenet", "ultrasound"), ("spaceynet", "robot"), ("posecap", "handheld"),
                                           ("posecap_norb", "turntable")])
def test_each_protocol_trains_three_seeds_in_its_theses_setting(name, setting):
    from posereg.claims import parse_claims, read_claims, setting_of
    from posereg.settings import CaptureSettings

    params = plan(ROOT, name, PARAMS).params
    assert len(params["seeds"]) >= 3  # a claim between trained methods needs seeds for a verdict
    assert setting_of(CaptureSettings.of(params).kind) == setting
    methods = set(params["models"]) | set(params["combine"]) | set(params["report"]["baselines"])
    own = [c for c in parse_claims(read_claims("theses"), methods | {
        m for e in read_claims("theses") for m in (e["a"], e["b"])}) if setting in c.settings]
    judged_here = [c for c in own if {c.a, c.b} <= methods]
    assert len(judged_here) >= 3, [c.name for c in own]


def _planted(tmp_path, edit, protocol: str = "posecap_norb") -> str:
    """The one-line refusal of ``protocol``'s file after ``edit`` (a function of its data)."""
    (tmp_path / "protocols").mkdir(parents=True)
    data = yaml.safe_load((ROOT / f"protocols/{protocol}.yaml").read_text())
    edit(data)
    (tmp_path / "protocols/bad.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    with pytest.raises(PoseregError) as err:
        plan(tmp_path, "bad", PARAMS)
    message = str(err.value)
    assert "\n" not in message
    return message


def test_a_shadowed_override_is_refused(tmp_path):
    # the NORB PoseNet's rate: train.lr never reaches posenet, whose own lr wins in resolve_variant
    def edit(data):
        data["set"] = [s for s in data["set"] if s != "models.posenet.lr=0.0003"] + ["train.lr=0.0001"]

    message = _planted(tmp_path, edit)
    assert "train.lr=0.0001 does not reach models.posenet, whose own lr: 0.0003 wins" in message
    params = yaml.safe_load(PARAMS.read_text())
    assert shadowed(["train.lr=0.002", "models.posenet.lr=0.0003", "models.emposecap.lr=0.01"], params) is None
    assert "loss=l1 does not reach models.posenet_bn_scaled_l2" in shadowed(["loss=l1"], params)


def test_a_departure_without_its_reason_is_refused(tmp_path):
    message = _planted(tmp_path, lambda d: d["departures"].pop("models.posecap.epochs"))
    assert message.endswith("bad.yaml: thesis_settings.models.posecap.epochs: this run's 80 is not the thesis's 1490 "
                            "(Table 4.2 (l. 398)) and departures gives no reason"), message


def test_a_reason_for_a_setting_that_does_not_depart_is_refused(tmp_path):
    message = _planted(tmp_path, lambda d: d["departures"].update({"loss": "stale"}))
    assert "departures.loss: this run takes the thesis's l2; drop the reason" in message


def test_a_setting_no_run_can_express_is_refused(tmp_path):
    message = _planted(tmp_path, lambda d: d["thesis_settings"].update({"train.momentum": {"value": 0.9, "cite": "x"}}))
    assert "thesis_settings.train.momentum: no such setting in params.yaml" in message
    message = _planted(tmp_path / "b", lambda d: d["thesis_settings"].update(
        {"models.posecap.kernels": {"value": 9, "cite": "x"}}))
    assert "thesis_settings.models.posecap.kernels: not a setting of posecap (posecap); expected one of" in message
    message = _planted(tmp_path / "c", lambda d: d["departures"].update({"train.momentum": "why"}))
    assert "departures.train.momentum: not a thesis setting of this protocol" in message


def test_a_departure_on_what_a_claim_compares_is_refused_before_anything_runs(tmp_path):
    """The ultrasound PoseNet thesis's plain L2 rows at beta 0.01: a reweighting of position against rotation,
    which the scaled rows are the test of. The command refuses it in one line (exit 2), naming the file, the
    key and the claim."""
    (tmp_path / "protocols").mkdir()
    shutil.copyfile(PARAMS, tmp_path / "params.yaml")
    data = yaml.safe_load((ROOT / "protocols/ultrasound_posenet.yaml").read_text())
    data["set"] += ["+models.posenet_bn.beta=0.01"]
    data["departures"]["train.beta"] = "0.01 on the angles of a plain row, so that its position learns"
    (tmp_path / "protocols/planted.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    proc = subprocess.run([sys.executable, "-m", "posereg", "protocol", "planted", "--dry-run",
                           "--params", str(tmp_path / "params.yaml")], cwd=tmp_path, capture_output=True, text=True)
    assert proc.returncode == 2 and proc.stdout == "", (proc.returncode, proc.stdout, proc.stderr)
    [line] = proc.stderr.strip().splitlines()
    assert f"{tmp_path / 'protocols/planted.yaml'}: departures.train.beta: the claim 'posenet_bn better than posenet' " \
           "compares beta (posenet_bn: 0.01 against posenet: 1 in this run; 1 against 1 in the thesis" in line, line


@pytest.mark.parametrize("edit, refusal", [
    # a uniform change of a loss's weight changes what a claim between two losses compares
    (lambda d: (d["set"].append("train.beta=0.5"), d["departures"].update({"train.beta": "why"})),
     "departures.train.beta: the claim 'posenet_bn_l1 better than posenet' compares beta, a weight of the loss"),
    # an override where the thesis is silent is held to params.yaml's value: No Dropout's one difference
    (lambda d: d["set"].append("+models.posenet_bn.dropout=0.0"),
     "set: +models.posenet_bn.dropout=0.0: the claim 'posenet_bn better than posenet' compares dropout"),
    # a size may scale, but not lose its order: the large row at 48 px against the others' 64
    (lambda d: d["set"].append("models.posenet_bn_large.image_size=48"),
     "departures.models.posenet_bn_large.image_size: the claim 'posenet_bn_large "),
    # a rate of its own for the LRN baseline: the ablation BN against LRN would compare rates too
    (lambda d: d["set"].append("+models.posenet.lr=0.0003"),
     "departures.train.lr: the claim 'posenet_bn better than posenet' compares lr"),
])
def test_a_change_of_what_a_claim_compares_is_refused(tmp_path, edit, refusal):
    message = _planted(tmp_path, edit, "ultrasound_posenet")
    assert refusal in message, message
    if "image_size" in refusal:
        assert "compares image_size (posenet_bn_large: 48 against posenet_bn: 64 in this run; 512 against 256" in message


def test_what_a_claim_compares():
    """Between two variants of one architecture everything; between two architectures the architecture, the
    objective and the optimiser, not each one's options or run size (a thesis tunes them per network)."""
    _, variants = apply(PARAMS, [])
    bn, lrn, caps = variants["posenet_bn"], variants["posenet"], variants["posecap"]
    within = set(compared_fields(bn, lrn))
    assert {"arch", "norm", "dropout", "loss", "beta", "lr", "epochs", "image_size"} <= within
    across = set(compared_fields(caps, lrn))
    assert {"arch", "loss", "beta", "scaled_range_floor", "target", "optimizer"} <= across
    assert not {"lr", "epochs", "batch_size", "image_size", "random_crop", "norm", "conv_channels"} & across
    # how a run computes is compared by no claim: a batch in pieces, its threads, the device
    assert not {"micro_batch_size", "threads", "device", "cudnn_benchmark"} & (within | across)
    assert "micro_batch_size" in bn["train"]  # a training setting like the others, only never compared


def test_run_values_are_the_resolved_settings():
    params, variants = apply(PARAMS, [])
    assert run_value("train.lr", params, variants) == {**{v: 0.001 for v in variants}, "posenet": 0.0003,
                                                       "emposecap": 0.01}
    assert run_value("train.lr", params, variants, {"models.posenet.lr", "models.emposecap.lr"}) == 0.001
    assert run_value("models.emposecap.routing_iterations", params, variants) == 2
    assert run_value("models.posecap.kernel", params, variants) == 9  # the architecture's default
    assert run_value("split.train_fraction", params, variants) == 0.7
    assert same(5e-05, 0.00005) and not same(1, [1]) and same(None, None) and not same(True, 1)


def test_a_bad_override_or_name_is_one_line_and_changes_nothing():
    before = PARAMS.read_bytes()
    with pytest.raises(PoseregError, match=r"does not apply to .*params.yaml: Could not override 'train.lr_schedul'"):
        apply(PARAMS, ["train.lr_schedul=none"])
    with pytest.raises(PoseregError, match=r"train.lr_schedule: expected one of"):  # the key as the user wrote it
        apply(PARAMS, ["train.lr_schedule=nonee"])
    with pytest.raises(PoseregError, match=r"report.visualize\[0\].variant: expected one of"):
        apply(PARAMS, ["~models.posenet_bn"])
    with pytest.raises(PoseregError, match=r"protocol 'nosuch': no .*nosuch.yaml; expected one of \['posecap'"):
        load_protocol(ROOT, "nosuch")
    assert PARAMS.read_bytes() == before
    assert available(ROOT) == sorted(NAMES)


def test_the_command_line_prints_the_settings_table_and_the_experiment():
    proc = subprocess.run([sys.executable, "-m", "posereg", "protocol", "ultrasound_posenet", "--dry-run",
                           "-S", "train.epochs=3"], cwd=ROOT, capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    table, command = proc.stdout.rstrip().rsplit("\n\n", 1)
    assert "| `train.batch_size` | 5 | Table 3.1 (l. 231), §2.3.1 (l. 148) | 32 | 32, so that" in table
    # the user's own override departs too, and the table says it is not the protocol's
    assert "| `train.epochs` | 20 | Table 3.1 (l. 236), §3 (l. 215): 20; §2.5 (l. 205) says 30" in table
    assert "| 3 | 15 epochs" in table
    assert command.startswith("dvc exp run -n ultrasound_posenet -S report.protocol=ultrasound_posenet -S 'seeds=[0,1,2,3]'")
    assert command.endswith("-S train.epochs=3")
    assert experiment_command("x", ["a=1", "~b"]) == ["dvc", "exp", "run", "-n", "x", "-S", "a=1", "-S", "~b"]
    bad = subprocess.run([sys.executable, "-m", "posereg", "protocol", "ultrasound_posenet", "--dry-run", "-S", "nokey=1"],
                         cwd=ROOT, capture_output=True, text=True)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1 and "nokey" in bad.stderr


def test_the_readme_lists_each_protocols_departures():
    """README "Thesis protocols": one row per protocol whose departing settings are the file's, computed."""
    readme = (ROOT / "README.md").read_text()
    for name in NAMES:
        ready = plan(ROOT, name, PARAMS)
        row = next(line for line in readme.splitlines() if line.startswith(f"| `{name}` |"))
        listed = set(re.findall(r"`([a-z_.*0-9]+)`", row.split("|")[-2]))
        assert listed == {r.setting for r in ready.rows if r.departs}, (name, listed)


def test_ultrasound_posenet_runs_through_dvc_exp_run_into_its_tables(tmp_path):
    """The protocol on a tiny forearm_1axis capture (Table 4.2's data): the eight rows, raw cm and Euler degrees.
    The protocol sets its own frames and epochs, so the tiny ones are overrides of the command."""
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    params["capture"]["ultrasound"].update(frames=16)
    params["image"].update(resize="square", size=40)
    params["train"].update(epochs=1, batch_size=4, image_size=32)
    params["report"].update(visualize_steps=2)
    repo = dvc_checkout(tmp_path / "repo", params)
    tiny = ["capture.ultrasound.preset=forearm_1axis", "models.posenet_bn_large.image_size=32",
            "models.posenet_bn_l1_large.image_size=32", "capture.ultrasound.frames=16", "train.epochs=1",
            "seeds=[0,1,2]"]
    overrides = [a for s in tiny for a in ("-S", s)]
    out = run([sys.executable, "-m", "posereg", "protocol", "ultrasound_posenet", *overrides], repo).stdout
    stages, recorded = out.split("dvc exp run records them:")  # the stages two at a time, then the experiment
    assert "Running stage 'report'" in stages and "Running stage" not in recorded, recorded
    assert run(["dvc", "exp", "list", "--name-only"], repo).stdout.split() == ["ultrasound_posenet"]
    # raw cm; y and z move by tracker noise only (under 5 % of x's spread): flagged and centred
    stats = json.loads((repo / "data/standardized/stats.json").read_text())
    assert stats["mean"][0] == 0.0 and stats["std"] == [1.0] * 3 and stats["zero_spread"] == [False, True, True]
    summary = json.loads((repo / "results/variants.json").read_text())
    assert set(summary) == POSENET_ROWS
    for variant in POSENET_ROWS:
        assert json.loads((repo / f"data/variants/{variant}.json").read_text())["train"]["target"] == "euler_xyz_deg"
    report = (repo / "reports/report.md").read_text()
    table = report[report.index("**Ultrasound PoseNet thesis, Table 4.2**"):].split("\n\n")[1].splitlines()
    assert "our % within_1cm_10deg_euler" in table[0] or "our % within_1cm_10deg" in table[0], table[0]
    metrics = json.loads((repo / "reports/metrics.json").read_text())
    assert any(k.endswith("_euler") for k in metrics["posenet_bn"]), sorted(metrics["posenet_bn"])
    assert metrics["posenet_bn"]["seeds"] == 3
    # the thesis's claims are judged (or say why not) in its own setting, ultrasound; Sattler's are outside it
    published = report[report.index("## Published"):report.index("## Head to head")]
    shown = re.findall(r"\*\*([A-Z][^*,]* thesis), ([^*]+)\*\*", published)
    own = load_protocol(ROOT, "ultrasound_posenet")["tables"]
    assert shown == [("Ultrasound PoseNet thesis", t) for t in own], shown  # its own tables only
    section = report[report.index("## Protocol"):report.index("## Learning audit")]
    assert "protocol `ultrasound_posenet` (`protocols/ultrasound_posenet.yaml`)" in section
    assert "| `models.posenet_bn_large.image_size` | 512 | §3.5 (l. 336) | 32 | 80 px" in section
    claims = report[report.index("## Claims"):report.index("## Published")]
    own, outside = claims.split("**Outside the thesis's setting**")
    assert "posenet_bn better than posenet" in own and "retrieve no worse than posenet_bn" in outside
