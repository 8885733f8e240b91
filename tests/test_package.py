"""posereg as a user installs it: a wheel of this checkout in a scratch virtual environment, its data files
(claims.yaml, published.yaml) read through the installed package, and a tiny `dvc repro` whose stages import
posereg from that install, not from a source tree."""

from __future__ import annotations

import json
import os
import shutil
import site
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import ROOT, dvc_checkout, tiny_params

pytestmark = pytest.mark.slow

CHECK = """
import json, sys
from importlib import resources
import posereg
from posereg.claims import read_claims
from posereg.published import load_published
from posereg.models import MODELS
from posereg.baselines import BASELINES
data = {name: resources.files("posereg").joinpath(name).is_file() for name in ("claims.yaml", "published.yaml")}
print(json.dumps({"file": posereg.__file__, "data": data, "claims": len(read_claims("theses")),
                  "published": len(load_published()), "models": MODELS.names(), "baselines": BASELINES.names()}))
"""


def _run(cmd: list, cwd: Path, env: dict) -> str:
    proc = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True)
    assert proc.returncode == 0, f"{' '.join(map(str, cmd))} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}"
    return proc.stdout


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> tuple[Path, dict]:
    """(the scratch venv, an environment whose PATH starts at its bin/ and that has no PYTHONPATH)."""
    tmp = tmp_path_factory.mktemp("package")
    tree = tmp / "tree"  # the build's own copy: setuptools writes build/ and *.egg-info beside the sources
    shutil.copytree(ROOT / "src", tree / "src", ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    shutil.copy2(ROOT / "pyproject.toml", tree / "pyproject.toml")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    _run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation", "-w", tmp / "dist", tree],
         tmp, env)
    venv = tmp / "venv"
    _run([sys.executable, "-m", "venv", "--system-site-packages", "--without-pip", venv], tmp, env)
    # The dependencies are this interpreter's (torch, pycolmap, dvc…): its site-packages as a plain .pth line,
    # which adds the folder without running the .pth files in it (this checkout's editable posereg is one).
    purelib = Path(_run([venv / "bin/python", "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                        tmp, env).strip())
    (purelib / "deps.pth").write_text("".join(f"{p}\n" for p in site.getsitepackages()))
    wheel = next((tmp / "dist").glob("posereg-*.whl"))
    _run([sys.executable, "-m", "pip", "--python", venv / "bin/python", "install", "-q", "--no-deps", "--no-index",
          wheel], tmp, env)
    shutil.rmtree(tree)
    env["PATH"] = f"{venv / 'bin'}{os.pathsep}{Path(sys.executable).parent}{os.pathsep}{env['PATH']}"
    return venv, env


def test_the_wheel_carries_the_data_files_and_reads_them(installed, tmp_path):
    venv, env = installed
    out = json.loads(_run([venv / "bin/python", "-c", CHECK], tmp_path, env))
    assert Path(out["file"]).is_relative_to(venv), out["file"]  # the install, not a source tree
    assert out["data"] == {"claims.yaml": True, "published.yaml": True}
    assert out["claims"] > 0 and out["published"] > 0
    package = Path(out["file"]).parent
    tracked = subprocess.run(["git", "ls-files", "src/posereg"], cwd=ROOT, capture_output=True, text=True,
                             check=True).stdout.split()
    data = [Path(f).relative_to("src/posereg") for f in tracked if not f.endswith(".py")]
    assert data and [f for f in data if not (package / f).is_file()] == []  # every data file is package data
    assert "posenet" in out["models"] and out["baselines"] == ["mean", "localize", "retrieve"]


def test_a_tiny_dvc_repro_runs_on_the_installed_package(installed, tmp_path):
    venv, env = installed
    params = tiny_params(**{"capture.source": "synthetic_ultrasound", "capture.ultrasound.preset": "forearm_1axis",
                            "capture.ultrasound.frames": 12})
    repo = dvc_checkout(tmp_path / "repo", params)
    where = _run(["python", "-c", "import posereg; print(posereg.__file__)"], repo, env)  # what the stages run
    assert Path(where.strip()).is_relative_to(venv), where
    _run(["dvc", "repro", "-q", "mean"], repo, env)  # capture to the split, then the chance baseline scored
    metrics = json.loads((repo / "results/mean/metrics.json").read_text())
    assert metrics["count"] == json.loads((repo / "data/split/split.json").read_text())["test"] > 0
