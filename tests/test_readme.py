"""The README's figures are the records they cite, so a stale figure fails here rather than misleads a reader."""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def bench_repro():
    spec = importlib.util.spec_from_file_location("bench_repro", ROOT / "bench" / "repro.py")
    module = importlib.util.module_from_spec(spec)
    import sys

    sys.path.insert(0, str(ROOT / "bench"))  # repro.py imports its neighbour machine.py
    try:
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(ROOT / "bench"))
    return module


def test_the_performance_table_is_the_recorded_run():
    """README "Performance" is `bench/repro.py --table` of the record it names, to the character."""
    record_path = re.search(r"--json (bench/results/[a-z_]+\.json)", README).group(1)
    record = json.loads((ROOT / record_path).read_text())
    table = bench_repro().table(record)
    assert table in README, "README's Performance table differs from: python bench/repro.py --table " + record_path
    assert record["commit"] in table and str(round(record["install_s"] + record["repro_s"])) in table


def test_the_table_renders_every_figure_of_a_record():
    record = {"date": "2026-01-01 00:00 UTC", "commit": "abc1234", "machine": "2 cores, X", "matmul_gflops_before": 150.4,
              "matmul_gflops_after": 90.6, "steal": 0.012, "install_s": 100.2, "repro_s": 600.4, "noop_s": 1.0,
              "dvc_version_s": 0.5, "stages": {"sfm": 40.0, "train@a-0": 300.0, "train@b-0": 200.0}, "jobs": 2}
    table = bench_repro().table(record)
    for figure in ("150 GFLOP/s before, 91 after", "steal 1.2%", "701 s (install 100 s, `dvc repro` 600 s)",
                   "500 s of stage time over 2 train stages, 2 at a time", "`train@a-0` 300 s",
                   "1.00 s against `dvc version`'s 0.50 s (2.00×)"):
        assert figure in table, figure


def test_the_claim_count_is_the_claims_file():
    claims = yaml.safe_load((ROOT / "src" / "posereg" / "claims.yaml").read_text())
    entries = claims["claims"] if isinstance(claims, dict) else claims
    stated = re.search(r"the theses' (\d+) claims", README)
    assert stated and int(stated.group(1)) == len(entries)


def test_the_readme_is_a_guide_not_a_notebook():
    """At most 3,200 words; no dated measurement outside the Performance table the record checks."""
    assert len(README.split()) <= 3200, len(README.split())
    before_performance = README.split("## Performance", 1)[0]
    assert not re.search(r"\b20\d\d-\d\d-\d\d\b", before_performance)


def bench_module(name: str):
    spec = importlib.util.spec_from_file_location(f"bench_{name}", ROOT / "bench" / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_scale_tables_are_the_recorded_run_and_name_its_largest_n():
    """docs/performance.md's scale tables are `bench/scale.py --table` of the record the README names, and the
    largest N the README says was verified is the record's."""
    record_path = re.search(r"--json (bench/results/scale\.json)", README).group(1)
    record = json.loads((ROOT / record_path).read_text())
    performance = (ROOT / "docs" / "performance.md").read_text()
    assert bench_module("scale").tables(record) in performance, "python bench/scale.py --table " + record_path
    largest = max(int(n) for runs in record["runs"].values() for n in runs)
    assert f"verified up to N = {largest} frames" in README


def test_the_scale_figures_the_readme_states_are_the_records():
    record = json.loads((ROOT / "bench" / "results" / "scale.json").read_text())
    scale = bench_module("scale")
    text = " ".join(README.split())

    def growths(source: str, stage: str) -> list[float]:
        runs = record["runs"][source]
        sizes = sorted(runs, key=int)
        return [scale.growth(runs[a][stage]["seconds"], runs[b][stage]["seconds"], int(b) / int(a))
                for a, b in zip(sizes, sizes[1:])]

    # from N = 500 on: the growths past the first doubling, every stage of both sources
    worst, fastest = max((g, stage) for source, runs in record["runs"].items() for stage in next(iter(runs.values()))
                         for g in growths(source, stage)[1:])
    assert worst <= 2.2
    assert fastest in ("capture", "crop_resize") and "The capture and crop_resize grow fastest" in text
    seconds = sum(stage["seconds"] for runs in record["runs"].values() for run in runs.values() for stage in run.values())
    assert f"the stages of both taking {seconds / 60:.0f} minutes in all" in text
    room = record["runs"]["synthetic_room"].values()
    assert all(max(run, key=lambda stage: run[stage]["seconds"]) == "sfm" for run in room)
    assert f"every stage growing at most {worst:.1f}× per doubling of N from N = 500 on" in text
    peak = max(stage["peak_mib"] for runs in record["runs"].values() for run in runs.values() for stage in run.values())
    assert f"the peak memory {peak:.0f} MiB" in text
    largest = max(record["labels"]["synthetic_room"], key=int)
    made = record["labels"]["synthetic_room"][largest]
    assert made["registered"] == made["total"] == int(largest)
    assert (f"at N = {largest} registers {made['registered']} of {made['total']} frames, median label error "
            f"{made['position_median_mm']:.1f} mm / {made['rotation_median_deg']:.2f}°") in text
    room_sfm = growths("synthetic_room", "sfm")
    assert f"SfM grows {room_sfm[1]:.1f}× from 500 to 1000 frames and {room_sfm[2]:.1f}× from 1000 to 2000" in text


def test_bench_repro_reads_each_stages_time_from_a_serial_and_from_a_parallel_run():
    stage_times = bench_repro().stage_times
    clock = iter([1.0, 4.0, 10.0])
    serial = ["[1/2 0:00] Running stage 'a':\n", "> cmd\n", "[2/2 0:03] Running stage 'b':\n"]
    assert stage_times(serial, lambda: next(clock)) == [("a", 3.0), ("b", 6.0)]
    parallel = ["[1/2 0:00] Running stage 'a':\n", "[2/2 0:00] Running stage 'b':\n", "  b| training\n",
                "[0:05] stage 'b' finished in 5.0 s\n", "[0:09] stage 'a' finished in 9.2 s\n"]
    assert stage_times(parallel, lambda: 0.0) == [("b", 5.0), ("a", 9.2)]
