"""The full default `dvc repro` from a fresh clone, time per stage, then a no-op `dvc repro`.

    python bench/repro.py                 # clones this checkout into a temp folder; uses this interpreter's dvc
    python bench/repro.py --make          # the same through `make repro` in the clone: its own install timed too
    python bench/repro.py --noop-only DIR # only the no-op timing, in a repository already reproduced
    python bench/repro.py --make --json bench/results/repro.json   # also record the figures (README Performance)
    python bench/repro.py --table bench/results/repro.json         # the README's Performance table from a record

The machine's own speed is printed before and after the run (a fixed fp32 matmul's GFLOP/s), and
the share of CPU time the host took for other machines during it (steal, from /proc/stat), so that
a slow hour on a shared machine can be told from a slow change. The no-op is timed five times
(median and fastest) beside DVC's own start-up (`dvc version`), measured the same way in the same
run: the ratio is what the pipeline adds to DVC's floor.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from machine import matmul_gflops

ROOT = Path(__file__).resolve().parents[1]


def timed(cmd: list[str], cwd: Path, env: dict, runs: int = 5) -> tuple[float, float, str]:
    """Median and fastest wall time of ``runs`` runs of ``cmd``, and the last run's output."""
    times, out = [], ""
    for _ in range(runs):
        t = time.perf_counter()
        out = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, check=True).stdout
        times.append(time.perf_counter() - t)
    return statistics.median(times), min(times), out


def cpu_times() -> list[int]:
    """The machine's cumulative CPU time in jiffies from /proc/stat: user nice system idle iowait irq softirq steal."""
    return [int(v) for v in Path("/proc/stat").read_text().split("\n")[0].split()[1:9]]


def cpu_model() -> str:
    """The CPU's model name (posereg.environment), and whether it has bf16 instructions: where it has none,
    training runs in fp32, about half as fast (train.precision auto)."""
    from posereg.environment import cpu_model as name
    from posereg.training import cpu_has_bf16

    return f"{name()}, {'bf16 instructions: training in bf16' if cpu_has_bf16() else 'no bf16 instructions: training in fp32'}"


def jobs(dest: Path) -> int:
    """How many stages at once ``make repro`` ran in ``dest`` (posereg.progress.default_jobs of its params.yaml)."""
    from posereg.progress import jobs_for

    return jobs_for(str(dest / "params.yaml"))


def steal_share(before: list[int], after: list[int]) -> float:
    """The share of this VM's CPU time taken by the host for others (steal) between two cpu_times()."""
    delta = [b - a for a, b in zip(before, after)]
    return delta[7] / max(sum(delta), 1)


def noop(dest: Path, env: dict) -> dict:
    median, fastest, out = timed(["dvc", "repro"], dest, env)
    floor, floor_fastest, _ = timed(["dvc", "version"], dest, env)
    print(f"no-op dvc repro: median {median:.2f} s, fastest {fastest:.2f} s; ran a stage: {'Running stage' in out}")
    print(f"dvc version (DVC's start-up): median {floor:.2f} s, fastest {floor_fastest:.2f} s; "
          f"no-op / start-up: {median / floor:.2f}x (target <= 1.5x)")
    return {"noop_s": round(median, 2), "dvc_version_s": round(floor, 2)}


STARTED = re.compile(r"Running stage '([^']+)'")
FINISHED = re.compile(r"stage '([^']+)' finished in ([0-9.]+) s")


def stage_times(lines, clock) -> list[tuple[str, float]]:
    """Each stage's own seconds from a repro's output: ``python -m posereg repro --jobs J``'s ``finished in`` lines
    where it printed them (stages overlap), else the time from one ``Running stage`` line to the next (and the
    last to the end)."""
    starts, finished = [], []
    for line in lines:
        if found := STARTED.search(line):
            starts.append((found[1], clock()))
        elif found := FINISHED.search(line):
            finished.append((found[1], float(found[2])))
    if finished:
        return finished
    ends = [t for _, t in starts[1:]] + [clock()]
    return [(name, end - t) for (name, t), end in zip(starts, ends)]


def table(record: dict) -> str:
    """The README's Performance table: every figure read from one record that --json wrote."""
    train = sum(s for name, s in record["stages"].items() if name.startswith("train@"))
    slowest = max(record["stages"].items(), key=lambda item: item[1])
    rows = [
        ("when, where", f"{record['date']}, commit {record['commit']}, {record['machine']}"),
        ("machine speed (fp32 1024² matmul)", f"{record['matmul_gflops_before']:.0f} GFLOP/s before, "
                                              f"{record['matmul_gflops_after']:.0f} after; steal {record['steal']:.1%}"),
        ("fresh-clone `make repro`", f"{record['install_s'] + record['repro_s']:.0f} s (install {record['install_s']:.0f} s, "
                                     f"`dvc repro` {record['repro_s']:.0f} s)"),
        ("of which training", f"{train:.0f} s of stage time over {sum(n.startswith('train@') for n in record['stages'])} "
                              f"train stages, {record.get('jobs', 1)} at a time; slowest stage `{slowest[0]}` "
                              f"{slowest[1]:.0f} s"),
        ("no-op `dvc repro`", f"{record['noop_s']:.2f} s against `dvc version`'s {record['dvc_version_s']:.2f} s "
                              f"({record['noop_s'] / record['dvc_version_s']:.2f}×)"),
    ]
    return "\n".join(["| what | measured |", "|---|---|", *(f"| {a} | {b} |" for a, b in rows)])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--make", action="store_true", help="make repro in the clone, its install timed too")
    ap.add_argument("--noop-only", type=Path, metavar="DIR", help="only the no-op timing, in DIR")
    ap.add_argument("--json", type=Path, help="write the figures here (with --make)")
    ap.add_argument("--table", type=Path, metavar="RECORD", help="print the README table of a --json record")
    args = ap.parse_args()
    if args.table:
        print(table(json.loads(args.table.read_text())))
        return
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ['PATH']}")
    if args.noop_only:
        noop(args.noop_only, env)
        return
    make = args.make
    if args.json and not make:
        sys.exit("--json records a make repro: add --make")
    before = matmul_gflops()
    print(f"machine: fp32 matmul {before:.0f} GFLOP/s (before)", flush=True)
    dest = Path(tempfile.mkdtemp()) / "fresh"
    subprocess.run(["git", "clone", "-q", str(ROOT), str(dest)], check=True)
    print(f"clone: {dest}", flush=True)
    if make:  # the clone's own virtual environment, installed as a new user's would be
        env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "PYTHONPATH")}
        env["PATH"] = os.pathsep.join(p for p in env["PATH"].split(os.pathsep) if not p.startswith(str(ROOT)))
        t = time.perf_counter()
        subprocess.run(["make", "install"], cwd=dest, env=env, check=True, capture_output=True)
        install = time.perf_counter() - t
        print(f"make install: {install:.1f} s", flush=True)
        env["PATH"] = f"{dest / '.venv' / 'bin'}{os.pathsep}{env['PATH']}"
    else:
        env["PYTHONPATH"] = str(dest / "src")  # the clone's own library, not whatever this interpreter has installed
    start = time.perf_counter()
    cmd = ["make", "repro"] if make else ["dvc", "repro"]
    proc = subprocess.Popen(cmd, cwd=dest, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    cpu_before = cpu_times()
    stages = stage_times(proc.stdout, lambda: time.perf_counter() - start)
    if proc.wait() != 0:
        sys.exit(f"{' '.join(cmd)} failed in {dest}")
    total = time.perf_counter() - start
    steal = steal_share(cpu_before, cpu_times())
    for name, seconds in stages:
        print(f"{seconds:8.1f} s  {name}")
    print(f"full dvc repro from a fresh clone: {total:.1f} s")
    if make:
        print(f"make repro with the install: {install + total:.1f} s (target <= 720 s)")
    after = matmul_gflops()
    print(f"machine: {steal:.1%} of CPU time stolen by the host during the run; fp32 matmul {after:.0f} GFLOP/s (after)")
    record = noop(dest, env)
    if args.json:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=dest, capture_output=True, text=True).stdout
        record |= {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "commit": commit.strip(),
                   "machine": f"{os.cpu_count()} cores, {cpu_model()}", "jobs": jobs(dest),
                   "matmul_gflops_before": round(before, 1), "matmul_gflops_after": round(after, 1),
                   "steal": round(steal, 4), "install_s": round(install, 1), "repro_s": round(total, 1),
                   "stages": {name: round(seconds, 1) for name, seconds in stages}}
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(record, indent=1) + "\n")
        print(f"recorded: {args.json}")


if __name__ == "__main__":
    main()
