"""``python -m posereg repro``: ``dvc repro`` with each stage numbered, ``[k/N 12:34]`` (the k-th stage run, of the
pipeline's N, and the time since the start), as ``make repro`` runs it, and with ``--jobs J`` up to J independent
stages at once (the train matrix, the baselines), each through DVC's own ``dvc repro --single-item``.

DVC releases its repository lock while a stage's command runs and locks each stage's inputs for reading and its
outputs for writing, so stages that share no output may run in separate ``dvc repro`` processes
(``--wait-for-lock`` waits out the moments another one holds the lock). Each stage's outputs depend only on its
inputs, its settings and its seed, so a run with J jobs writes the same bytes as one with one job.
"""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path

from posereg.errors import PoseregError

RUNNING = re.compile(r"^Running stage '([^']+)'")


def pipeline_stages(cwd: str | None = None) -> list[str]:
    """Every stage of the pipeline (``dvc stage list``): at most that many run. ``dvc repro --dry`` cannot say how
    many will: it stops at an input not yet written (a fresh clone) and, on a changed workspace, lists only the
    stages changed before any runs (measured: 7 listed where a code edit re-ran 16)."""
    listed = subprocess.run(["dvc", "stage", "list", "--name-only"], cwd=cwd, capture_output=True, text=True)
    return [line.strip() for line in listed.stdout.splitlines() if line.strip() and not line.startswith("WARNING")]


def numbered(line: str, k: int, total: int, elapsed: float) -> str:
    """``[3/27 1:05] Running stage 'sfm':`` for DVC's line of the k-th stage to run of at most ``total``."""
    minutes, seconds = divmod(int(elapsed), 60)
    return f"[{k}/{max(total, k)} {minutes}:{seconds:02d}] {line}"


class Numbering:
    """Numbers DVC's ``Running stage`` lines across every ``dvc repro`` process of one run, and writes each line
    whole (two processes' lines never interleave mid-line); given a ``stage``, every other line names it."""

    def __init__(self, total: int) -> None:
        self.total, self.k, self.start = total, 0, time.monotonic()
        self._lock = threading.Lock()

    def write(self, line: str, stage: str | None = None) -> None:
        with self._lock:
            if RUNNING.match(line):
                self.k += 1
                line = numbered(line, self.k, self.total, time.monotonic() - self.start)
            elif stage:
                line = f"  {stage}| {line}"
            sys.stdout.write(line)
            sys.stdout.flush()

    def finished(self, stage: str, seconds: float, status: int, peak_mib: float) -> None:
        """``[2:10] stage 'x' finished in 63.2 s, peak 812 MiB``: where stages overlap, the only place a stage's own
        time and memory show (the peak resident memory of its ``dvc repro`` process or the command it ran)."""
        minutes, secs = divmod(int(time.monotonic() - self.start), 60)
        outcome = f"finished in {seconds:.1f} s" if not status else f"failed (exit {status}) after {seconds:.1f} s"
        peak = f", peak {peak_mib:.0f} MiB" if math.isfinite(peak_mib) else ""
        self.write(f"[{minutes}:{secs:02d}] stage '{stage}' {outcome}{peak}\n")


def _stream(cmd: list[str], cwd: str | None, out: Numbering, stage: str | None = None) -> int:
    """Run ``cmd``, its output through ``out``; its exit status."""
    with subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                          bufsize=1) as proc:
        for line in proc.stdout:
            out.write(line, stage)
    return proc.returncode


# Runs the command after the file name and writes to that file the peak resident memory (KiB) of the command and
# every process it waited for. It is a process of its own because Linux starts a child's peak at its parent's
# (inherited across fork and exec): measured from this runner, every stage would read at least the runner's size.
_PEAK = ("import resource, signal, subprocess, sys\n"
         "signal.signal(signal.SIGINT, signal.SIG_IGN)\n"  # Ctrl-C reaches the command; this reports its end
         "code = subprocess.call(sys.argv[2:])\n"
         "open(sys.argv[1], 'w').write(str(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss))\n"
         "sys.exit(code if code >= 0 else 128 - code)\n")


def _measured(cmd: list[str], cwd: str | None, out: Numbering, stage: str | None = None) -> tuple[int, float]:
    """:func:`_stream` of ``cmd``, and its peak resident memory in MiB: the largest of the command and every
    process it waited for (``dvc repro`` and the stage's own command)."""
    with tempfile.TemporaryDirectory() as tmp:
        peak = Path(tmp) / "peak_kib"
        status = _stream([sys.executable, "-c", _PEAK, str(peak), *cmd], cwd, out, stage)
        return status, int(peak.read_text()) / 1024 if peak.exists() else math.nan  # nan: the wrapper was killed


def schedule(needs: Mapping[str, set[str]], run: Callable[[str], int], jobs: int) -> int:
    """Run every stage of ``needs`` (stage: the stages it waits for, within ``needs``) through ``run``, up to
    ``jobs`` at once, each as soon as what it needs has succeeded, in the order given among those ready. Stops
    starting stages after the first failure, waits for those running, and returns the first non-zero status."""
    waiting, running, done, failed = dict(needs), {}, set(), 0
    finished: list[tuple[str, int]] = []
    changed = threading.Condition()

    def work(stage: str) -> None:
        status = run(stage)
        with changed:
            finished.append((stage, status))
            changed.notify()

    with changed:
        while waiting or running:
            if not failed:
                for stage in [s for s, wait in waiting.items() if wait <= done][: jobs - len(running)]:
                    del waiting[stage]
                    running[stage] = threading.Thread(target=work, args=(stage,), daemon=True)
                    running[stage].start()
            if not running:
                break
            while not finished:
                changed.wait()
            stage, status = finished.pop()
            running.pop(stage).join()
            if status:
                failed = failed or status
            else:
                done.add(stage)
    return failed


def pipeline(cwd: str | None = None) -> tuple[dict[str, set[str]], int]:
    """Each stage that must be considered (a changed stage and every stage downstream of it), in dvc.yaml's order
    (the train matrix in params.yaml's order of models, the longest PoseNet rows first; the short baselines
    after it): the stages it reads from within that set, empty when ``dvc status`` would say the pipeline is up
    to date; and how many stages the pipeline has."""
    import networkx as nx
    from dvc.repo import Repo

    with Repo(cwd or os.curdir) as repo, repo.lock:
        graph = repo.index.graph  # edge a -> b: stage a reads an output of stage b
        name = {stage: stage.addressing for stage in graph}
        changed = {stage for stage in graph if stage.changed()}
        listed = list(repo.index.stages)
    consider = set(changed).union(*(nx.ancestors(graph, stage) for stage in changed))
    order = [stage for stage in listed if stage in consider]
    return {name[stage]: {name[dep] for dep in graph.successors(stage) if dep in consider} for stage in order}, len(graph)


def repro(args: list[str], cwd: str | None = None, jobs: int = 1) -> int:
    """Run ``dvc repro <args>`` numbering each stage it starts, or, with ``jobs`` > 1 and no arguments, the whole
    pipeline ``jobs`` independent stages at a time; the exit status."""
    if jobs <= 1 or args:
        return _stream(["dvc", "repro", *args], cwd, Numbering(len(pipeline_stages(cwd))))
    needs, total = pipeline(cwd)
    if not needs:
        print("Data and pipelines are up to date.")
        return 0
    out = Numbering(total)

    def run(stage: str) -> int:
        start = time.monotonic()
        status, peak_mib = _measured(["dvc", "--wait-for-lock", "repro", "--single-item", stage], cwd, out, stage)
        out.finished(stage, time.monotonic() - start, status, peak_mib)
        return status

    return schedule(needs, run, jobs)


def default_jobs(threads: list[int], cpus: int | None = None) -> int:
    """Stages at once that fill the CPU: its cores over the most ``train.threads`` of any variant; one at a time
    where any variant takes torch's default of every core (0)."""
    if not threads or 0 in threads:
        return 1
    return max(1, (cpus or os.cpu_count() or 1) // max(threads))


def variant_threads(params: dict) -> list[int]:
    """Each variant's ``train.threads`` (its own or the shared one)."""
    from posereg.settings import load_settings
    from posereg.variants import resolve_settings

    return [resolve_settings(params, name)[2].threads for name in load_settings(params).models]


def jobs_for(params_path: str = "params.yaml") -> int:
    """:func:`default_jobs` of params.yaml's variants (one without a params.yaml)."""
    from posereg.settings import load_params

    return default_jobs(variant_threads(load_params(params_path))) if os.path.exists(params_path) else 1


def main(argv: list[str]) -> int:
    """``python -m posereg repro [--jobs J] [dvc repro's arguments]``; J defaults to :func:`jobs_for`."""
    jobs, args = parse_jobs(argv)
    return repro(args, jobs=jobs_for() if jobs is None else jobs)


def parse_jobs(args: Iterable[str]) -> tuple[int | None, list[str]]:
    """(``--jobs J`` or ``-j J`` if given, the other arguments, for dvc repro)."""
    rest, jobs, args = [], None, list(args)
    while args:
        arg = args.pop(0)
        if arg in ("-j", "--jobs") and args:
            value = args.pop(0)
        elif arg.startswith("--jobs="):
            value = arg.split("=", 1)[1]
        else:
            rest.append(arg)
            continue
        if not value.isdigit() or int(value) < 1:
            raise PoseregError(f"--jobs: expected a whole number >= 1, got {value!r}")
        jobs = int(value)
    return jobs, rest
