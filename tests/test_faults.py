"""Faults lose nothing: a training run killed with SIGKILL mid-epoch resumes from its last
checkpoint and ends with the same weights and metrics as an uninterrupted run."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import torch
import yaml

from conftest import ROOT, tiny_params, write_split


def train_cmd(out: str, live: str) -> list[str]:
    """The train stage's command as dvc.yaml gives it, every path flag passed, into ``out`` and ``live``."""
    return [sys.executable, str(ROOT / "stages/train.py"), "--variant", "posenet", "--split", "data/split",
            "--frames", "data/frames", "--labels", "data/labels", "--stats", "data/standardized/stats.json",
            "--resume-dir", ".resume", "--out", out, "--live", live]


def test_sigkill_mid_training_resumes_to_the_same_weights(work):
    write_split(work)
    params = tiny_params(**{"train.epochs": 4, "train.resume_every_s": 0})
    (work / "params.yaml").write_text(yaml.safe_dump(params))
    env = dict(os.environ, OMP_NUM_THREADS="1")
    subprocess.run(train_cmd("full", "live_full"), cwd=work, env=env, check=True, capture_output=True, timeout=600)

    state = work / ".resume" / "posenet-seed0.pt"
    proc = subprocess.Popen(train_cmd("resumed", "live_resumed"), cwd=work, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.time() + 300
    while not state.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    assert state.exists(), "no resume state was written"
    time.sleep(0.3)  # into the next epoch
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert proc.returncode == -signal.SIGKILL
    assert not (work / "resumed").exists(), "a killed run left a half-written model folder"
    saved_epoch = torch.load(state, weights_only=True)["epoch"]
    assert 1 <= saved_epoch < 4

    run = subprocess.run(train_cmd("resumed", "live_resumed"), cwd=work, env=env, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr[-2000:]
    assert f"resuming after epoch {saved_epoch}" in run.stderr
    assert not state.exists(), "the resume state is removed once training completes"
    assert not [p for p in work.iterdir() if p.name.startswith((".resumed.", ".live_resumed."))], "stale temp folders"
    a = torch.load(work / "full/model.pt", weights_only=True)["state_dict"]
    b = torch.load(work / "resumed/model.pt", weights_only=True)["state_dict"]
    for k in a:
        assert torch.equal(a[k], b[k]), k
    assert (work / "live_full/metrics.json").read_bytes() == (work / "live_resumed/metrics.json").read_bytes()
    for tsv in (work / "live_full/plots").rglob("*.tsv"):
        assert tsv.read_bytes() == (work / "live_resumed/plots" / tsv.relative_to(work / "live_full/plots")).read_bytes()
