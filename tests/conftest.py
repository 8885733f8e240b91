"""Shared fixtures: a real tiny capture made once, copied into each test's own folder."""

from __future__ import annotations

import copy
import hashlib
import os
import shutil
import subprocess
import sys
from dataclasses import replace
from pathlib import Path

import pytest
import torch
import yaml

from posereg import io

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True, scope="session")
def one_torch_thread():
    # The tests' tensors are small: on a 2-core machine that is busy with anything else, a
    # second intra-op thread spins at its barriers (10-30x slower measured); one is steady.
    threads = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(threads)
BASE = yaml.safe_load((ROOT / "params.yaml").read_text())
# Plain training settings for tests that build their own train section (no schedule, no warm-up,
# no regularisation); a test sets what it is about on top. The shipped ones are in params.yaml.
PLAIN_TRAIN = {"beta": 1.0, "scaled_range_floor": 0.05, "weight_decay": 0.0, "lr_schedule": "none", "lr_decay": 1.0,
               "decay_steps": 1,
               "step_epochs": 10, "lr_steps": [], "target": "quaternion", "warmup_steps": 0, "random_crop": 0,
               "validation_fraction": 0.0, "patience": 0,
               "depth_weight": 0.0, "depth_max_mm": 10000.0, "device": "auto", "precision": "auto", "threads": 0,
               "cudnn_benchmark": False, "resume_every_s": 60.0, "images_in_memory_mib": 4096.0, "max_steps": None,
               "micro_batch_size": None}


def falls_tenfold(model: torch.nn.Module, loss_fn, lr: float, max_steps: int, floor: float | None = None) -> bool:
    """Adam on ``loss_fn(model)`` until the loss is a tenth of its first value (or of ``floor``, if lower)."""
    optimizer = torch.optim.Adam(model.parameters(), lr=lr)
    first = None
    for _ in range(max_steps):
        loss = loss_fn(model)
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        if first is None:
            first = loss.item() if floor is None else min(loss.item(), floor)
        if loss.item() < first / 10:
            return True
    return False


def tiny_params(**overrides) -> dict:
    params = copy.deepcopy(BASE)
    params["capture"]["room"].update(frames=6, width=160, height=120)
    params["image"].update(resize="none")
    params["train"].update(epochs=1, batch_size=2, image_size=32, precision="fp32")
    params["models"] = {"posenet": {"arch": "posenet", "norm": "batch"}, "other": {"arch": "posenet", "norm": "batch"}}
    params["report"]["headline"] = "posenet"  # the conclusion leads with one of this run's variants
    params["report"]["visualize"] = []  # params.yaml's name variants this run lacks
    return with_dotted(params, overrides)


def with_dotted(params: dict, overrides: dict) -> dict:
    """``params`` with each dotted key of ``overrides`` (``capture.room.frames``) set, in place."""
    for dotted, value in overrides.items():
        node = params
        *parents, last = dotted.split(".")
        for p in parents:
            node = node[p]
        node[last] = value
    return params


def digest(path: Path) -> str:
    h = hashlib.sha256()
    for f in sorted(p for p in path.rglob("*") if p.is_file()):
        h.update(f.relative_to(path).as_posix().encode())
        h.update(f.read_bytes())
    return h.hexdigest()


@pytest.fixture(scope="session")
def captured(tmp_path_factory) -> Path:
    """A real tiny capture, crop_resize output and labels, made once and copied per case."""
    from posereg.capture import capture_source
    from posereg.images import crop_resize_folder
    from posereg.settings import CaptureSettings, Crop, Image, Sfm

    base = tmp_path_factory.mktemp("captured")
    params = tiny_params()
    capture_source(replace(CaptureSettings.of(params), seed=0), base / "data/raw")
    crop_resize_folder(base / "data/raw", base / "data/frames", Crop.of(params), Image.of(params),
                       sfm_out=base / "data/sfm_frames", sfm_max_size=Sfm.of(params).max_image_size)
    labels = base / "data/labels"
    labels.mkdir()
    table = io.read_table(base / "data/frames/frames.csv")
    table["source"], table["registered"] = "known", True
    io.write_table(table, labels / "poses.csv")
    io.write_json({"source": "known", "origin": "the test", "capture": "synthetic_room",
                   "units": "m", "total": 6, "registered": 6, "unregistered": []}, labels / "sfm.json")
    return base


@pytest.fixture
def work(captured, tmp_path) -> Path:
    dest = tmp_path / "w"
    shutil.copytree(captured, dest)
    return dest


def write_split(work: Path, mutate=None) -> None:
    from posereg.poses import split_closeness, standardize_table
    from posereg.settings import Standardize

    table = io.read_table(work / "data/labels/poses.csv")
    std, stats = standardize_table(table, "m", Standardize("zscore", 0.0, 0.0), None)  # a plain z-score
    (work / "data/standardized").mkdir(exist_ok=True)
    io.write_json(stats.to_dict(), work / "data/standardized/stats.json")
    (work / "data/split").mkdir(exist_ok=True)
    train, test = std.iloc[:4].copy(), std.iloc[4:].copy()
    if mutate:
        mutate(train)
    io.write_table(train, work / "data/split/train.csv")
    io.write_table(test, work / "data/split/test.csv")
    real = {name: (stats.destandardize(t[io.POSITION].to_numpy()), t[io.QUATERNION].to_numpy()) for name, t in
            (("train", train), ("test", test))}
    io.write_json({"strategy": "first rows", "train": len(train), "test": len(test),
                   **split_closeness(*real["train"], *real["test"])}, work / "data/split/split.json")




def run(cmd: list[str], cwd: Path) -> subprocess.CompletedProcess:
    """``cmd`` in ``cwd`` with this interpreter's bin first on PATH (dvc, python); fails the test on a non-zero exit."""
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True)
    assert proc.returncode == 0, f"{' '.join(cmd)} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc


def dvc_checkout(dest: Path, params: dict) -> Path:
    """A copy of this checkout's files (tracked and untracked, not ignored) at ``dest`` as a fresh git
    repo with ``params`` as its params.yaml, committed; a local run's outputs stay behind."""
    files = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard", "-z"],
        cwd=ROOT, capture_output=True, text=True, check=True,
    ).stdout.split("\0")
    outputs = ("data/", "models/", "results/", "reports/", "dvclive/")
    for rel in filter(None, files):
        if (ROOT / rel).is_file() and (not rel.startswith(outputs) or rel.endswith(".gitignore") or rel.endswith(".gitkeep")):
            (dest / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(ROOT / rel, dest / rel)
    (dest / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    run(["git", "init", "-q"], dest)
    run(["git", "-c", "user.name=t", "-c", "user.email=t@t", "add", "-A"], dest)
    run(["git", "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "tiny"], dest)
    return dest
