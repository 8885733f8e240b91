"""``python -m posereg repro``: dvc repro with its stages numbered, on a real two-stage DVC pipeline."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from posereg.progress import numbered


def test_a_stage_line_gets_its_number_of_how_many_and_the_time():
    assert numbered("Running stage 'sfm':\n", 3, 27, 65.4) == "[3/27 1:05] Running stage 'sfm':\n"
    assert numbered("Running stage 'x':\n", 5, 4, 0) == "[5/5 0:00] Running stage 'x':\n"  # never k of fewer


def test_repro_numbers_every_stage_of_a_fresh_pipeline_and_keeps_dvcs_exit_status(tmp_path):
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    (tmp_path / "dvc.yaml").write_text("stages:\n  a:\n    cmd: echo 1 > a.txt\n    outs: [a.txt]\n"
                                       "  b:\n    cmd: cp a.txt b.txt\n    deps: [a.txt]\n    outs: [b.txt]\n")
    for cmd in (["git", "init", "-q"], ["dvc", "init", "-q"]):
        subprocess.run(cmd, cwd=tmp_path, env=env, check=True)
    out = subprocess.run([sys.executable, "-m", "posereg", "repro"], cwd=tmp_path, env=env, capture_output=True,
                         text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    # N is every stage of the pipeline
    lines = [line for line in out.stdout.splitlines() if "Running stage" in line]
    assert [line.split(" ")[0] for line in lines] == ["[1/2", "[2/2"], lines
    (tmp_path / "dvc.yaml").write_text("stages:\n  a:\n    cmd: exit 3\n")
    failed = subprocess.run([sys.executable, "-m", "posereg", "repro"], cwd=tmp_path, env=env, capture_output=True,
                            text=True)
    assert failed.returncode != 0 and "[1/1 " in failed.stdout
