"""``python -m posereg repro``: ``dvc repro`` with each stage numbered, ``[k/N 12:34]`` (the k-th stage run, of the
pipeline's N, and the time since the start), as ``make repro`` runs it. DVC's own output passes through
unchanged."""

from __future__ import annotations

import re
import subprocess
import sys
import time

RUNNING = re.compile(r"^Running stage '([^']+)'")


def stages_to_run(args: list[str], cwd: str | None = None) -> list[str]:
    """Every stage of the pipeline (``dvc stage list``): at most that many run. ``dvc repro --dry`` cannot say how
    many will: it stops at an input not yet written (a fresh clone) and, on a changed workspace, lists only the
    stages changed before any runs (measured: 7 listed where a code edit re-ran 16)."""
    listed = subprocess.run(["dvc", "stage", "list", "--name-only"], cwd=cwd, capture_output=True, text=True)
    return [line.strip() for line in listed.stdout.splitlines() if line.strip() and not line.startswith("WARNING")]


def numbered(line: str, k: int, total: int, elapsed: float) -> str:
    """``[3/27 1:05] Running stage 'sfm':`` for DVC's line of the k-th stage to run of at most ``total``."""
    minutes, seconds = divmod(int(elapsed), 60)
    return f"[{k}/{max(total, k)} {minutes}:{seconds:02d}] {line}"


def repro(args: list[str], cwd: str | None = None) -> int:
    """Run ``dvc repro <args>``, numbering each stage it starts; its exit status."""
    total, k, start = len(stages_to_run(args, cwd)), 0, time.monotonic()
    with subprocess.Popen(["dvc", "repro", *args], cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                          text=True, bufsize=1) as proc:
        for line in proc.stdout:
            if RUNNING.match(line):
                k += 1
                line = numbered(line, k, total, time.monotonic() - start)
            sys.stdout.write(line)
            sys.stdout.flush()
    return proc.returncode
