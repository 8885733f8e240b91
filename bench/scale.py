"""How the pipeline grows with the capture's size: the stages of dvc.yaml run one by one, as DVC runs them,
on the synthetic room and the synthetic ultrasound forearm at N = 250, 500, 1000, 2000 frames (capture,
crop_resize, sfm with retrieval pairs, standardize, split, scoring, one epoch of posenet_bn, evaluate).

Per stage it prints the wall time, the peak resident memory of the stage's process (os.wait4's
ru_maxrss) and, from the second N on, the growth factor per doubling of N: 2.0 is linear, 4.0 quadratic.
For a source labelled by SfM it also prints how many frames SfM
registered and mapped and the labels' median error. The machine's own speed (a fixed matmul's GFLOP/s) is
printed before and after, so a slow hour can be told from a slow stage. --json writes every figure.

    python bench/scale.py [--frames 250 500 1000 2000] [--sources synthetic_room synthetic_ultrasound] [--json F]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from posereg.environment import cpu_model

ROOT = Path(__file__).resolve().parents[1]
STAGES = ("capture", "crop_resize", "sfm", "standardize", "split", "scoring", "variants", "train", "evaluate")
VARIANT = "posenet_bn"


def stage_commands() -> dict[str, str]:
    """dvc.yaml's cmd of each stage in STAGES, the train matrix's item filled in for posenet_bn, seed 0."""
    stages = yaml.safe_load((ROOT / "dvc.yaml").read_text())["stages"]
    return {name: " ".join(stages[name]["cmd"].split()).replace("${item.variant}", VARIANT).replace("${item.seed}", "0")
            for name in STAGES}


def scale_params(source: str, frames: int) -> dict:
    """params.yaml for one run: the shipped defaults, ``frames`` of ``source``, retrieval pairs, one variant,
    one epoch, one training seed."""
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    params["capture"]["source"] = source
    if source == "synthetic_ultrasound":
        params["capture"]["ultrasound"]["frames"] = frames
    else:
        params["capture"]["room"]["frames"] = frames
    params["sfm"]["matching"] = "retrieval"
    params["models"] = {VARIANT: params["models"][VARIANT]}
    params["report"].update(headline=VARIANT, visualize=[v for v in params["report"]["visualize"] if v["variant"] == VARIANT])
    params["train"]["epochs"] = 1
    params["seeds"] = [0]
    return params


def machine_gflops() -> float:
    """The fixed matmul's GFLOP/s, measured in a child: torch is never imported here, as every stage's
    child would otherwise inherit this process's peak memory (Linux keeps ru_maxrss across fork and exec)."""
    code = "from machine import matmul_gflops; print(matmul_gflops())"
    out = subprocess.run([sys.executable, "-c", code], cwd=Path(__file__).parent, capture_output=True, text=True,
                         check=True)
    return float(out.stdout)


def run_stage(command: str, cwd: Path) -> tuple[float, float]:
    """(wall seconds, peak resident MiB) of one stage's process."""
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src") + os.pathsep + os.environ.get("PYTHONPATH", ""))
    t = time.perf_counter()
    with open(cwd / "stages.log", "a") as log:
        proc = subprocess.Popen(command.replace("python ", f"{sys.executable} ", 1), shell=True, cwd=cwd, env=env,
                                stdout=log, stderr=subprocess.STDOUT)
        _, status, usage = os.wait4(proc.pid, 0)
    seconds = time.perf_counter() - t
    if os.waitstatus_to_exitcode(status) != 0:
        raise SystemExit(f"{command.split()[1]} failed in {cwd}: see {cwd / 'stages.log'}")
    return seconds, usage.ru_maxrss / 1024  # KiB on Linux


def run_capture(source: str, frames: int, work: Path) -> dict[str, tuple[float, float]]:
    work.mkdir(parents=True)
    (work / "stages").symlink_to(ROOT / "stages")
    (work / "params.yaml").write_text(yaml.safe_dump(scale_params(source, frames), sort_keys=False))
    return {name: run_stage(cmd, work) for name, cmd in stage_commands().items()}


def labels(work: Path) -> dict | None:
    """What the sfm stage made of the capture (frames registered, mapped, the labels' median error against the
    capture's own poses), so a fast stage can be told from one that registered nothing; None where the
    source brings its own poses."""
    sfm = json.loads((work / "data" / "labels" / "sfm.json").read_text())
    if sfm["source"] != "sfm":
        return None
    error = sfm["label_error"]
    return {"registered": sfm["registered"], "total": sfm["total"], "mapped": sfm["mapped"],
            "position_median_mm": round(1000 * error["position_median"], 2),
            "rotation_median_deg": round(error["rotation_median_deg"], 3)}


def labels_line(source: str, by_n: dict[str, dict]) -> str:
    return f"{source} SfM labels: " + "; ".join(
        f"N={n}: {v['registered']}/{v['total']} registered ({v['mapped']} mapped), median error "
        f"{v['position_median_mm']:.1f} mm / {v['rotation_median_deg']:.2f}°" for n, v in by_n.items())


def with_total(run: dict[str, tuple[float, float]]) -> dict[str, tuple[float, float]]:
    return {**run, "total": (sum(t for t, _ in run.values()), max(m for _, m in run.values()))}


def growth(t_small: float, t_large: float, ratio: float) -> float:
    """The time's factor per doubling of N between two sizes ``ratio`` apart."""
    return (t_large / t_small) ** (1 / math.log2(ratio))


def table(source: str, runs: dict[int, dict[str, tuple[float, float]]]) -> str:
    sizes = sorted(runs)
    full = {n: with_total(runs[n]) for n in sizes}
    head = ["stage"] + [f"N={n}: s / MiB" for n in sizes] + [f"x per doubling {a}->{b}" for a, b in zip(sizes, sizes[1:])]
    lines = [f"{source}:", "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for stage in [*STAGES, "total"]:
        cells = [f"{full[n][stage][0]:.1f} / {full[n][stage][1]:.0f}" for n in sizes]
        cells += [f"{growth(full[a][stage][0], full[b][stage][0], b / a):.2f}" for a, b in zip(sizes, sizes[1:])]
        lines.append("| " + " | ".join([stage, *cells]) + " |")
    return "\n".join(lines)


def tables(record: dict) -> str:
    """The README's scale tables: every figure read from one record that --json wrote."""
    out = [f"machine: {record['machine']}; fp32 1024² matmul {record['machine_gflops_before']:.0f} GFLOP/s before, "
           f"{record['machine_gflops_after']:.0f} after ({record['date']}, commit {record['commit']})"]
    for source, runs in record["runs"].items():
        out.append(table(source, {int(n): {stage: (v["seconds"], v["peak_mib"]) for stage, v in run.items()}
                                  for n, run in runs.items()}))
        if source in record.get("labels", {}):
            out[-1] += "\n\n" + labels_line(source, record["labels"][source])
    return "\n\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, nargs="+", default=[250, 500, 1000, 2000])
    ap.add_argument("--sources", nargs="+", default=["synthetic_room", "synthetic_ultrasound"])
    ap.add_argument("--json", type=Path, help="write every figure here")
    ap.add_argument("--keep", type=Path, help="run in this folder and keep it (default: a temporary one)")
    ap.add_argument("--table", type=Path, metavar="RECORD", help="print the README tables of a --json record")
    args = ap.parse_args()
    if args.table:
        print(tables(json.loads(args.table.read_text())))
        return
    record = {"machine_gflops_before": round(machine_gflops(), 1), "runs": {}, "labels": {}}
    print(f"machine: fp32 1024² matmul {record['machine_gflops_before']:.0f} GFLOP/s", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        base = args.keep or Path(tmp)
        for source in args.sources:
            runs, made = {}, {}
            for n in args.frames:
                runs[n] = run_capture(source, n, base / f"{source}-{n}")
                print(f"{source} N={n}: " + ", ".join(f"{k} {t:.1f} s {m:.0f} MiB" for k, (t, m) in runs[n].items()),
                      flush=True)
                if (made_n := labels(base / f"{source}-{n}")) is not None:
                    made[str(n)] = made_n
            record["runs"][source] = {str(n): {k: {"seconds": round(t, 2), "peak_mib": round(m, 1)}
                                               for k, (t, m) in r.items()} for n, r in runs.items()}
            print(table(source, runs), flush=True)
            if made:
                record["labels"][source] = made
                print(labels_line(source, made), flush=True)
    record["machine_gflops_after"] = round(machine_gflops(), 1)
    print(f"machine: fp32 1024² matmul {record['machine_gflops_after']:.0f} GFLOP/s after")
    if args.json:
        commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True, text=True)
        record |= {"date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "commit": commit.stdout.strip(),
                   "machine": f"{os.cpu_count()} cores, {cpu_model()}"}
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(record, indent=1) + "\n")


if __name__ == "__main__":
    main()
