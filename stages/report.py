"""report: reports/report.md from the capture, label, split and evaluation outputs."""

import argparse
from pathlib import Path

from posereg import io
from posereg.params import Section, load_params
from posereg.report import build_report, load_results
from posereg.stage import atomic_dir, run_stage


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--out", default="reports")
    args = ap.parse_args()
    variants = list(Section.of(load_params(args.params), "models").data)
    results = load_results(Path("results"), variants)
    text = build_report(
        io.read_json("data/raw/capture.json"), io.read_json("data/labels/sfm.json"),
        io.read_json("data/split/split.json"), results,
    )
    with atomic_dir(args.out) as tmp:
        (tmp / "report.md").write_text(text)
    print(f"report: {Path(args.out) / 'report.md'} with {len(results)} methods")


if __name__ == "__main__":
    run_stage(main)
