"""``python -m posereg repro``: dvc repro with its stages numbered, on a real two-stage DVC pipeline."""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

from posereg.progress import Numbering, _measured, numbered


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


def test_schedule_runs_independent_stages_together_and_each_after_what_it_needs():
    import threading
    import time

    from posereg.progress import schedule

    events, lock = [], threading.Lock()

    def run(stage):
        with lock:
            events.append(("start", stage))
        time.sleep(0.2)
        with lock:
            events.append(("end", stage))
        return 0

    needs = {"a": set(), "b": {"a"}, "c": {"a"}, "d": {"b", "c"}}
    assert schedule(needs, run, jobs=2) == 0
    at = {e: i for i, e in enumerate(events)}
    assert at[("end", "a")] < min(at[("start", "b")], at[("start", "c")])
    assert max(at[("start", "b")], at[("start", "c")]) < min(at[("end", "b")], at[("end", "c")])  # b, c overlap
    assert at[("start", "d")] > max(at[("end", "b")], at[("end", "c")])
    events.clear()
    assert schedule(needs, run, jobs=1) == 0
    assert [e for e in events if e[0] == "start"] == [("start", s) for s in "abcd"]  # one at a time, in order


def test_schedule_starts_nothing_after_a_failure_and_returns_its_status():
    from posereg.progress import schedule

    ran = []

    def run(stage):
        ran.append(stage)
        return 3 if stage == "b" else 0

    assert schedule({"a": set(), "b": {"a"}, "c": {"b"}, "d": {"a"}}, run, jobs=1) == 3
    assert ran == ["a", "b"]


def test_default_jobs_are_the_cores_over_the_most_threads_and_one_for_torchs_default():
    from posereg.progress import default_jobs

    assert default_jobs([1, 1], cpus=2) == 2
    assert default_jobs([1, 2], cpus=8) == 4
    assert default_jobs([1, 0], cpus=8) == 1
    assert default_jobs([4], cpus=2) == 1


PARALLEL = """stages:
  a:
    cmd: python -c "import time; open('a.t', 'w').write(repr(time.time())); time.sleep(2); open('a.txt', 'w').write('a')"
    outs: [a.txt]
  b:
    cmd: python -c "import time; open('b.t', 'w').write(repr(time.time())); time.sleep(2); open('b.txt', 'w').write('b')"
    outs: [b.txt]
  c:
    cmd: cat a.txt b.txt > c.txt
    deps: [a.txt, b.txt]
    outs: [c.txt]
"""


def test_repro_with_two_jobs_runs_independent_stages_at_once_through_dvc_and_leaves_status_clean(tmp_path):
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    (tmp_path / "dvc.yaml").write_text(PARALLEL)
    (tmp_path / ".gitignore").write_text("*.t\n")
    for cmd in (["git", "init", "-q"], ["dvc", "init", "-q"]):
        subprocess.run(cmd, cwd=tmp_path, env=env, check=True)
    out = subprocess.run([sys.executable, "-m", "posereg", "repro", "--jobs", "2"], cwd=tmp_path, env=env,
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
    started = [float((tmp_path / f"{s}.t").read_text()) for s in "ab"]
    assert abs(started[0] - started[1]) < 1.5, started  # b started while a slept
    assert (tmp_path / "c.txt").read_text() == "ab"
    assert sorted(line.split("] ")[1] for line in out.stdout.splitlines() if "Running stage" in line) == [
        f"Running stage '{s}':" for s in "abc"]
    status = subprocess.run(["dvc", "status"], cwd=tmp_path, env=env, capture_output=True, text=True)
    assert "up to date" in status.stdout, status.stdout
    again = subprocess.run([sys.executable, "-m", "posereg", "repro", "--jobs", "2"], cwd=tmp_path, env=env,
                           capture_output=True, text=True)
    assert again.returncode == 0 and "Running stage" not in again.stdout, again.stdout
    (tmp_path / "dvc.yaml").write_text(PARALLEL.replace("open('b.txt', 'w').write('b')", "open('b.txt', 'w').write('B')"))
    edited = subprocess.run([sys.executable, "-m", "posereg", "repro", "--jobs", "2"], cwd=tmp_path, env=env,
                            capture_output=True, text=True)
    ran = {line.split("'")[1] for line in edited.stdout.splitlines() if "Running stage" in line}
    assert edited.returncode == 0 and ran == {"b", "c"}, edited.stdout  # the changed stage and what reads it
    assert (tmp_path / "c.txt").read_text() == "aB"
    bad = subprocess.run([sys.executable, "-m", "posereg", "repro", "--jobs", "two"], cwd=tmp_path, env=env,
                         capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr.strip() == "error: --jobs: expected a whole number >= 1, got 'two'"


def test_a_stage_reports_the_peak_memory_of_the_command_its_dvc_process_ran(capsys):
    # as dvc repro runs a stage's command: a child that waits for a grandchild holding 300 MiB
    grandchild = "b = bytearray(300 * 2**20); b[::4096] = b'x' * len(b[::4096]); print('held')"
    child = f"import subprocess, sys; subprocess.run([sys.executable, '-c', {grandchild!r}], check=True)"
    out = Numbering(1)
    status, peak = _measured([sys.executable, "-c", child], None, out, "s")
    assert status == 0 and "  s| held" in capsys.readouterr().out
    # the grandchild's 300 MiB and its interpreter: neither the sum of the processes nor this test process's size
    assert 300 <= peak < 400, peak
    small, _ = _measured([sys.executable, "-c", "pass"], None, out)
    failed, floor = _measured([sys.executable, "-c", "import sys; sys.exit(3)"], None, out)
    assert small == 0 and failed == 3 and floor < 100, floor
    out.finished("s", 1.5, 0, peak)
    assert capsys.readouterr().out.endswith(f"stage 's' finished in 1.5 s, peak {peak:.0f} MiB\n")
    killed, unknown = _measured([sys.executable, "-c", "import os, signal; os.kill(os.getppid(), signal.SIGKILL)"],
                                None, out)
    assert killed == -9 and math.isnan(unknown)  # the wrapper itself killed: no figure, and no traceback
    out.finished("s", 1.5, killed, unknown)
    assert capsys.readouterr().out.endswith("stage 's' failed (exit -9) after 1.5 s\n")
