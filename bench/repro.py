"""The full default `dvc repro` from a fresh clone, time per stage, then a no-op `dvc repro`.

    python bench/repro.py      # clones this checkout into a temp folder; uses this interpreter's dvc
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    dest = Path(tempfile.mkdtemp()) / "fresh"
    subprocess.run(["git", "clone", "-q", str(ROOT), str(dest)], check=True)
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    start = time.perf_counter()
    stages, last = [], None
    proc = subprocess.Popen(["dvc", "repro"], cwd=dest, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    for line in proc.stdout:
        if line.startswith("Running stage"):
            now = time.perf_counter() - start
            if last:
                stages.append((last[0], now - last[1]))
            last = (line.split("'")[1], now)
    if proc.wait() != 0:
        sys.exit(f"dvc repro failed in {dest}")
    total = time.perf_counter() - start
    stages.append((last[0], total - last[1]))
    for name, seconds in stages:
        print(f"{seconds:8.1f} s  {name}")
    print(f"full dvc repro from a fresh clone: {total:.1f} s")
    t = time.perf_counter()
    out = subprocess.run(["dvc", "repro"], cwd=dest, env=env, capture_output=True, text=True, check=True).stdout
    noop = time.perf_counter() - t
    print(f"no-op dvc repro: {noop:.2f} s ({noop / total:.4f} of the full run); ran a stage: {'Running stage' in out}")


if __name__ == "__main__":
    main()
