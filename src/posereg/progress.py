"""``python -m posereg repro``: ``dvc repro`` with each stage numbered, ``[k/N 12:34]`` (which stage of how many
will run, and the time since the start), as ``make repro`` runs it. DVC's own output passes through unchanged;
the count is what ``dvc repro --dry`` says would run, or, where the dry run cannot tell (a fresh clone: it stops at
the first stage whose inputs are not yet written), every stage of the pipeline (``dvc stage list``)."""

from __future__ import annotations

import re
import subprocess
import sys
import time

RUNNING = re.compile(r"^Running stage '([^']+)'")


def stages_to_run(args: list[str], cwd: str | None = None) -> list[str]:
    """The stages ``dvc repro <args>`` would run, in order (``dvc repro --dry``); every stage of the pipeline
    where the dry run fails on an input that only an earlier stage writes."""
    dry = subprocess.run(["dvc", "repro", "--dry", *args], cwd=cwd, capture_output=True, text=True)
    if dry.returncode == 0:
        return [m.group(1) for line in dry.stdout.splitlines() if (m := RUNNING.match(line))]
    listed = subprocess.run(["dvc", "stage", "list", "--name-only"], cwd=cwd, capture_output=True, text=True)
    return [line.strip() for line in listed.stdout.splitlines() if line.strip() and not line.startswith("WARNING")]


def numbered(line: str, k: int, total: int, elapsed: float) -> str:
    """``[3/27 1:05] Running stage 'sfm':`` for DVC's line of the k-th stage to run."""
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
