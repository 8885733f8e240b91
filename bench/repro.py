"""The full default `dvc repro` from a fresh clone, time per stage, then a no-op `dvc repro`.

    python bench/repro.py                 # clones this checkout into a temp folder; uses this interpreter's dvc
    python bench/repro.py --noop-only DIR # only the no-op timing, in a repository already reproduced

The no-op is timed five times (median and fastest) beside DVC's own start-up (`dvc version`),
measured the same way in the same run: the ratio is what the pipeline adds to DVC's floor.
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def timed(cmd: list[str], cwd: Path, env: dict, runs: int = 5) -> tuple[float, float, str]:
    """Median and fastest wall time of ``runs`` runs of ``cmd``, and the last run's output."""
    times, out = [], ""
    for _ in range(runs):
        t = time.perf_counter()
        out = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, check=True).stdout
        times.append(time.perf_counter() - t)
    return statistics.median(times), min(times), out


def noop(dest: Path, env: dict) -> None:
    median, fastest, out = timed(["dvc", "repro"], dest, env)
    floor, floor_fastest, _ = timed(["dvc", "version"], dest, env)
    print(f"no-op dvc repro: median {median:.2f} s, fastest {fastest:.2f} s (target <= 2 s); ran a stage: "
          f"{'Running stage' in out}")
    print(f"dvc version (DVC's start-up): median {floor:.2f} s, fastest {floor_fastest:.2f} s; "
          f"no-op / start-up: {median / floor:.1f}x")


def main() -> None:
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    if sys.argv[1:2] == ["--noop-only"]:
        noop(Path(sys.argv[2]), env)
        return
    dest = Path(tempfile.mkdtemp()) / "fresh"
    subprocess.run(["git", "clone", "-q", str(ROOT), str(dest)], check=True)
    env["PYTHONPATH"] = str(dest / "src")  # the clone's own library, not whatever this interpreter has installed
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
    noop(dest, env)


if __name__ == "__main__":
    main()
