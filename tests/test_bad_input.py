"""Bad input, stage by stage: a non-zero exit, one line naming the file, row or param and what
was expected, no traceback, no half-written output, and nothing the user gave is modified."""

from __future__ import annotations

import os
import re
import runpy
import shutil
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from conftest import ROOT, digest, tiny_params, with_dotted, write_split
from posereg import io
from posereg.errors import PoseregError


def dvc_flags(script: str, args: list[str]) -> list[str]:
    """The flags dvc.yaml's cmd gives ``script`` (its paths are declared there only), ``args`` replacing some;
    a flag whose value dvc.yaml templates (``${item.variant}``) comes from ``args`` alone."""
    flags = {}
    for stage in yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"].values():
        words = stage["cmd"].split()
        if words[1] == f"stages/{script}":
            flags = {flag: value for flag, value in zip(words[2::2], words[3::2]) if "${" not in value}
    flags.update(zip(args[::2], args[1::2]))
    return [word for pair in flags.items() for word in pair]


def run_stage(workdir: Path, script: str, args: list[str], params: dict, capsys) -> tuple[int, str]:
    (workdir / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    argv, cwd = sys.argv, Path.cwd()
    sys.argv = [script, *dvc_flags(script, args)]  # the stage reads params.yaml from its working folder, as under dvc
    try:
        os.chdir(workdir)
        capsys.readouterr()
        try:
            runpy.run_path(str(ROOT / "stages" / script), run_name="__main__")
            code = 0
        except SystemExit as exc:
            code = exc.code
        return code, capsys.readouterr().err
    finally:
        sys.argv = argv
        os.chdir(cwd)


def edit_csv(path: Path, fn) -> None:
    df = pd.read_csv(path, dtype={"image": str})
    df = fn(df)
    df.to_csv(path, index=False)


def _frame(work: Path, i: int = 1, where: str = "raw") -> Path:
    return work / f"data/{where}/frames/{i:06d}.png"


CASES = {
    # capture
    "unknown capture source": ("capture.py", ["--out", "data/raw2"], {"capture.source": "lidar"}, None,
                               r"capture.source: expected one of \['synthetic_room"),
    "too few frames": ("capture.py", ["--out", "data/raw2"], {"capture.room.frames": 1}, None, r"capture.room.frames: expected an integer >= 2"),
    "a file where the output's folder should be": ("capture.py", ["--out", "out/raw"], {},
                                                   lambda w: (w / "out").write_text("not a folder"),
                                                   r"out/raw: cannot write this output \(.*\); expected a writable folder"),
    # scoring
    "a negative threshold": ("scoring.py", ["--out", "data/scoring2.json"], {"evaluate.thresholds.m": [[-1, 2]]}, write_split,
                             r"evaluate.thresholds.m"),
    # crop_resize
    "crop box outside the image": ("crop_resize.py", ["--out", "data/f2"], {"crop.mode": "box", "crop.box": [100, 0, 100, 50]},
                                   None, r"crop.box: expected a box inside the 160x120 image"),
    "missing image file": ("crop_resize.py", ["--out", "data/f2"], {}, lambda w: _frame(w).unlink(), r"000001.png: image file not found"),
    "zero-byte image": ("crop_resize.py", ["--out", "data/f2"], {}, lambda w: _frame(w).write_bytes(b""),
                        r"000001.png: not a readable image"),
    "truncated image": ("crop_resize.py", ["--out", "data/f2"], {},
                        lambda w: _frame(w).write_bytes(_frame(w).read_bytes()[:200]), r"000001.png: not a readable image"),
    "not an image": ("crop_resize.py", ["--out", "data/f2"], {}, lambda w: _frame(w).write_text("hello"),
                     r"000001.png: not a readable image"),
    "images of mixed sizes": ("crop_resize.py", ["--out", "data/f2"], {},
                              lambda w: io.write_image(np.zeros((50, 70, 3), np.uint8), _frame(w)),
                              r"000001.png: image is 70x50, but 000000.png is 160x120"),
    "unreadable frames folder": ("crop_resize.py", ["--out", "data/f2"], {},
                                 lambda w: (shutil.rmtree(w / "data/raw/frames"), (w / "data/raw/frames").write_text("x")),
                                 r"000000.png: image file not found"),
    "manifest entry escaping the data root": ("crop_resize.py", ["--out", "data/f2"], {},
                                              lambda w: edit_csv(w / "data/raw/capture.csv", lambda d: d.assign(image=["../../x.png"] + list(d.image[1:]))),
                                              r"'../../x.png': path escapes the data folder"),
    "absolute manifest path": ("crop_resize.py", ["--out", "data/f2"], {},
                               lambda w: edit_csv(w / "data/raw/capture.csv", lambda d: d.assign(image=["/etc/passwd"] + list(d.image[1:]))),
                               r"'/etc/passwd': path escapes the data folder"),
    "duplicate image names": ("crop_resize.py", ["--out", "data/f2"], {},
                              lambda w: edit_csv(w / "data/raw/capture.csv", lambda d: d.assign(image=[d.image[0]] * 2 + list(d.image[2:]))),
                              r"capture.csv: row 3: duplicate image name '000000.png'"),
    # sfm
    "too few frames for SfM": ("sfm.py", ["--out", "data/l2", "--capture", "data/frames/capture.json"], {},
                               lambda w: (edit_csv(w / "data/sfm_frames/frames.csv", lambda d: d.iloc[:1]),
                                          io.write_json({"source": "synthetic_room", "labels": "sfm", "units": "m",
                                                         "has_ground_truth": True}, w / "data/frames/capture.json")),
                               r"sfm: needs at least 2 images, got 1"),
    "retrieval matching of no neighbours": ("sfm.py", ["--out", "data/l2"], {"sfm.matching": "retrieval", "sfm.retrieval_k": 0},
                                            None, r"^error: sfm.retrieval_k: expected an integer >= 1, got 0$"),
    # standardize
    "pose with NaN": ("standardize.py", ["--out", "data/s2"], {},
                      lambda w: edit_csv(w / "data/labels/poses.csv", lambda d: d.assign(tx=[np.nan] + list(d.tx[1:]))),
                      r"poses.csv: row 2 \(000000.png\): pose .* is not finite"),
    "pose with infinity": ("standardize.py", ["--out", "data/s2"], {},
                           lambda w: edit_csv(w / "data/labels/poses.csv", lambda d: d.assign(ty=list(d.ty[:2]) + [np.inf] + list(d.ty[3:]))),
                           r"poses.csv: row 4 \(000002.png\): pose"),
    "zero quaternion": ("standardize.py", ["--out", "data/s2"], {},
                        lambda w: edit_csv(w / "data/labels/poses.csv", lambda d: d.assign(qw=0.0, qx=0.0, qy=0.0, qz=0.0)),
                        r"zero quaternion"),
    "a capture with nothing to learn": ("standardize.py", ["--out", "data/s2"], {},
                                        lambda w: edit_csv(w / "data/labels/poses.csv",
                                                           lambda d: d.assign(**d.loc[0, io.POSE_COLUMNS].to_dict())),
                                        r"standardize: capture synthetic_room: all \d+ labelled frames have the same "
                                        r"position .* and the same rotation .*: nothing to learn; expected the position "
                                        r"or the rotation to vary"),
    "pose file with missing columns": ("standardize.py", ["--out", "data/s2"], {},
                                       lambda w: edit_csv(w / "data/labels/poses.csv", lambda d: d.drop(columns=["qz"])),
                                       r"poses.csv: missing columns \['qz'\]"),
    # split
    "train_fraction outside (0, 1)": ("split.py", ["--poses", "data/labels/poses.csv", "--out", "data/sp2"],
                                      {"split.train_fraction": 1.5}, None, r"split.train_fraction: expected a number in \(0.0, 1.0\)"),
    "split leaving one side empty": ("split.py", ["--poses", "data/labels/poses.csv", "--out", "data/sp2"],
                                     {"split.train_fraction": 0.95}, None, r"expected both sides non-empty"),
    "unknown split strategy": ("split.py", ["--poses", "data/labels/poses.csv", "--out", "data/sp2"],
                               {"split.strategy": "kfold"}, None, r"split.strategy: expected one of \['random', 'blocks'"),
    # train
    "unknown variant": ("train.py", ["--variant", "nope", "--out", "m2", "--live", "l2"], {}, write_split, r"models.nope: unknown variant"),
    "unknown architecture": ("train.py", ["--variant", "posenet", "--out", "m2", "--live", "l2"],
                             {"models.posenet.arch": "resnet"}, write_split, r"unknown architecture 'resnet'"),
    "unknown loss": ("train.py", ["--variant", "posenet", "--out", "m2", "--live", "l2"], {"loss": "huber"}, write_split,
                     r"models.posenet.loss: expected one of"),
    "unknown optimiser": ("train.py", ["--variant", "posenet", "--out", "m2", "--live", "l2"],
                          {"train.optimizer": "lbfgs"}, write_split, r"models.posenet.optimizer: expected one of"),
    "negative learning rate": ("train.py", ["--variant", "posenet", "--out", "m2", "--live", "l2"],
                               {"train.lr": -0.001}, write_split, r"models.posenet.lr: expected a number in \(0.0, inf\)"),
    "image size below the architecture's smallest": ("train.py", ["--variant", "posenet", "--out", "m2", "--live", "l2"],
                                                     {"train.image_size": 16}, write_split,
                                                     r"models.posenet.image_size: 16 px does not suit posenet; expected at least 31 px"),
    "NaN loss during training": ("train.py", ["--variant", "posenet", "--out", "m2", "--live", "l2", "--resume-dir", "r2"], {},
                                 lambda w: write_split(w, lambda t: t.__setitem__("tx", np.nan)), r"train@posenet: loss became nan"),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_bad_input_gives_one_clear_line(case, work, capsys):
    script, args, overrides, setup, message = CASES[case]
    if setup:
        setup(work)
    inputs = {p: digest(work / p) for p in ("data/raw", "data/frames", "data/sfm_frames", "data/labels")
              if (work / p).is_dir()}
    before = {p for p in work.rglob("*")}
    code, err = run_stage(work, script, args, tiny_params(**overrides), capsys)
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err
    assert re.search(message, lines[0]), lines[0]
    new = {p for p in work.rglob("*") if p not in before and p.name != "params.yaml"}
    assert not new, f"half-written output left behind: {sorted(map(str, new))}"
    assert inputs == {p: digest(work / p) for p in inputs}, "an input was modified"


def test_model_of_another_variant_is_refused(work, capsys, tmp_path):
    write_split(work)
    params = tiny_params()
    code, err = run_stage(work, "train.py", ["--variant", "other", "--out", "models/other", "--live", "dvclive/other"], params, capsys)
    assert code == 0, err
    code, err = run_stage(work, "scoring.py", [], params, capsys)
    assert code == 0, err
    (work / "models/posenet/seed0").mkdir(parents=True)  # other's weights where posenet's belong
    os.replace(work / "models/other/model.pt", work / "models/posenet/seed0/model.pt")
    code, err = run_stage(work, "evaluate.py", [], params, capsys)
    assert code == 2 and "holds variant 'other', expected 'posenet'" in err, err
    assert not (work / "results/variants").exists() and not (work / "results/variants.json").exists()
    (work / "junk.pt").write_bytes(b"not a model")
    from posereg.__main__ import main

    with pytest.raises(SystemExit) as exc:
        main(["predict", "--model", str(work / "junk.pt"), str(_frame(work, 0, "frames"))])
    assert exc.value.code == 2 and "junk.pt: not a posereg model file" in capsys.readouterr().err


def test_a_headline_that_names_no_variant_is_refused_by_the_variants_stage_before_any_training(tmp_path, capsys):
    params = tiny_params()
    params["report"]["headline"] = "posenet_bn_l1"  # not among tiny_params' two variants
    code, err = run_stage(tmp_path, "variants.py", ["--out", "data/variants"], params, capsys)
    assert code == 2 and err.strip() == (
        "error: report.headline: expected one of ['posenet', 'other'], got 'posenet_bn_l1'"), err
    assert not (tmp_path / "data/variants").exists()  # nothing written
    params["report"]["headline"] = "other"
    assert run_stage(tmp_path, "variants.py", ["--out", "data/variants"], params, capsys)[0] == 0


@pytest.mark.parametrize("args, where, expected", [
    (["protocol", "spaceynet", "--params", "nope.yaml", "--dry-run"], ROOT,
     "error: nope.yaml: no such params file; expected the project's params.yaml (--params)"),
    (["protocol", "spaceynet", "--dry-run", "-S", "train.epocs=3"], ROOT, "-S train.epocs: did you mean 'train.epochs'?"),
    (["protocol", "spaceynet", "--dry-run"], None, "no protocols/ folder in"),
    (["predict", "--model", "m.pt", "--out", "/nonexistent/dir/p.csv", "x.png"], ROOT,
     "error: --out /nonexistent/dir/p.csv: no folder /nonexistent/dir; expected an existing folder to write the CSV in"),
    (["repro", "--jobs", "0"], ROOT, "error: --jobs: expected a whole number >= 1, got '0'"),
])
def test_every_command_line_error_is_one_line_and_exit_2(args, where, expected, tmp_path):
    import subprocess

    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    proc = subprocess.run([sys.executable, "-m", "posereg", *args], cwd=where or tmp_path, env=env, capture_output=True,
                          text=True)
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    assert expected in proc.stderr, proc.stderr


PLANTED = [  # (dotted key, value, the one line expected): typos get the nearest valid name
    ("train.epochs", "ten", "error: train.epochs: expected an integer >= 1, got 'ten'"),
    ("train.epocs", 3, "error: params.yaml: unknown key 'train.epocs'; did you mean 'train.epochs'?"),
    ("models.posenet.dropuot", 0.1, "error: params.yaml: unknown key 'models.posenet.dropuot'; did you mean "
                                    "'models.posenet.dropout'?"),
    ("models.posenet.dropout", "half", "error: models.posenet.dropout: expected"),
    ("sfm.overlapp", 3, "error: params.yaml: unknown key 'sfm.overlapp'; did you mean 'sfm.overlap'?"),
    ("capture.ultrasound.frames", "many", "error: capture.ultrasound.frames: expected an integer >= 2, got 'many'"),
    ("capture.room.trajectory", "spiral", "error: capture.room.trajectory: expected one of ['handheld', 'robot']"),
    ("capture.frames", 10, "error: params.yaml: 'capture.frames' has moved to 'capture.room.frames'"),
    ({"capture.source": "folder", "capture.folder.options": {"fov": 50}},
     None, "error: capture.folder.options: unknown key(s) ['fov'] for format 'images'; did you mean 'fov_deg'?"),
]
# Every section's typo and wrong type, each source's and the import format's: checked in-process by what the
# sources stage runs (load_params, check_run, check_source); PLANTED takes a few of them through dvc repro.
EVERY_SECTION = [
    ({"capture.sede": 0}, "params.yaml: unknown key 'capture.sede'; did you mean 'capture.seed'?"),
    ({"capture.seed": -1}, "capture.seed: expected an integer >= 0, got -1"),
    ({"capture.room.frmes": 5}, "params.yaml: unknown key 'capture.room.frmes'; did you mean 'capture.room.frames'?"),
    ({"capture.turntable.lightings": 9}, "capture.turntable.lightings: expected an integer in [1, 6], got 9"),
    ({"capture.ultrasound.noise_m": 1}, "params.yaml: unknown key 'capture.ultrasound.noise_m'; did you mean "
                                        "'capture.ultrasound.noise_mm'?"),
    ({"capture.ultrasound.noise_mm": 80}, "capture.ultrasound.noise_mm: expected a number in [0.0, 50.0], got 80"),
    ({"capture.source": "folder", "capture.folder.format": "kitti"}, "capture.folder.format: expected one of"),
    ({"capture.source": "folder", "capture.folder.options": {"fov_deg": 200}},
     "capture.folder.options.fov_deg: expected a horizontal field of view in (0, 180) degrees, got 200"),
    ({"capture.source": "folder", "capture.folder.format": "middlebury", "capture.folder.options": {"turn": "left"}},
     "capture.folder.options.turn: expected one of ['auto', 'none', 'ccw', 'cw'], got 'left'"),
    ({"capture.source": "folder", "capture.folder.format": "7scenes", "capture.folder.options": {"depth": "no"}},
     "capture.folder.options.depth: expected true or false, got 'no'"),
    ({"capture.source": "folder", "capture.folder.format": "tum", "capture.folder.options": {"fx": 500}},
     "capture.folder.options: intrinsics need all of fx, fy, cx, cy; missing ['fy', 'cx', 'cy']"),
    ({"crop.mdoe": "auto"}, "params.yaml: unknown key 'crop.mdoe'; did you mean 'crop.mode'?"),
    ({"crop.mode": "zoom"}, "crop.mode: expected one of ['auto', 'none', 'center_square', 'box'], got 'zoom'"),
    ({"image.sise": 10}, "params.yaml: unknown key 'image.sise'; did you mean 'image.size'?"),
    ({"image.size": "big"}, "image.size: expected an integer >= 8, got 'big'"),
    ({"sfm.overlap": "x"}, "sfm.overlap: expected an integer >= 1, got 'x'"),
    ({"standardize.metod": "none"}, "params.yaml: unknown key 'standardize.metod'; did you mean 'standardize.method'?"),
    ({"standardize.method": "minmax"}, "standardize.method: expected one of ['zscore', 'none'], got 'minmax'"),
    ({"split.train_fration": 0.7}, "params.yaml: unknown key 'split.train_fration'; did you mean "
                                   "'split.train_fraction'?"),
    ({"split.train_fraction": 2.0}, "split.train_fraction: expected a number in (0.0, 1.0), got 2.0"),
    ({"localize.ratoi": 0.8}, "params.yaml: unknown key 'localize.ratoi'; did you mean 'localize.ratio'?"),
    ({"localize.ratio": True}, "localize.ratio: expected a number in (0.0, 1.0), got True"),
    ({"retrieve.kk": 1}, "params.yaml: unknown key 'retrieve.kk'; did you mean 'retrieve.k'?"),
    ({"retrieve.k": 0}, "retrieve.k: expected an integer >= 1, got 0"),
    ({"evaluate.angel_error": "euler"}, "params.yaml: unknown key 'evaluate.angel_error'; did you mean "
                                        "'evaluate.angle_error'?"),
    ({"evaluate.angle_error": "x"}, "evaluate.angle_error: expected one of ['geodesic', 'euler'], got 'x'"),
    ({"report.alpah": 0.05}, "params.yaml: unknown key 'report.alpah'; did you mean 'report.alpha'?"),
    ({"report.alpha": 2}, "report.alpha: expected a number in (0.0, 1.0), got 2"),
    ({"losss": "l1"}, "params.yaml: unknown key 'losss'; did you mean 'loss'?"),
    ({"loss": "huber"}, "loss: expected one of ['l2', 'l1'"),
    ({"models.posenet.arch": "resnet"}, "models.posenet.arch: unknown architecture 'resnet'"),
]


@pytest.mark.parametrize(("edits", "expected"), EVERY_SECTION + [
    (e if isinstance(e, dict) else {e: v}, line.removeprefix("error: ")) for e, v, line in PLANTED])
def test_a_typo_and_a_wrong_type_in_every_section_are_refused_by_the_sources_stage_checks(edits, expected, tmp_path):
    from posereg.capture import check_source
    from posereg.settings import CaptureSettings, load_params
    from posereg.training import check_run

    path = tmp_path / "params.yaml"
    path.write_text(yaml.safe_dump(with_dotted(tiny_params(), edits), sort_keys=False))
    with pytest.raises(PoseregError) as exc:
        params = load_params(path)  # the sources stage's three checks, in its order (stages/sources.py)
        check_run(params)
        check_source(CaptureSettings.of(params))
    line = str(exc.value).replace(str(path), "params.yaml")
    assert line.startswith(expected) and "\n" not in line, line


def test_dvc_repro_refuses_a_planted_setting_at_its_first_stage_before_anything_is_written(tmp_path):
    """The sources stage checks every setting (posereg.training.check_run): a bad one stops dvc repro in one line
    naming the key, before capture (or any stage but sources) writes anything."""
    import subprocess

    from conftest import dvc_checkout

    repo = dvc_checkout(tmp_path / "repo", tiny_params())
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    good = (repo / "params.yaml").read_text()
    for dotted, value, expected in PLANTED:
        params = with_dotted(yaml.safe_load(good), dotted if isinstance(dotted, dict) else {dotted: value})
        (repo / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
        proc = subprocess.run(["dvc", "repro"], cwd=repo, env=env, capture_output=True, text=True)
        errors = [line for line in (proc.stdout + proc.stderr).splitlines() if line.startswith("error: ")]
        assert proc.returncode != 0 and len(errors) == 1 and errors[0].startswith(expected), (dotted, errors)
        ran = [line for line in proc.stdout.splitlines() if line.startswith("Running stage")]
        assert ran == ["Running stage 'sources':"], (dotted, ran)
        written = [p for p in (repo / "data").rglob("*") if p.is_file() and not p.name.startswith(".git")]
        assert not written, (dotted, written)  # nothing written, not even the manifests
