"""report: reports/report.md and a self-contained report.html, with figures and lineage."""

import argparse
from dataclasses import fields
from pathlib import Path

from posereg.report import (Inputs, build_report, draw_figures, findings, load_run, to_html, write_headline_json,
                            write_metrics_csv, write_metrics_json, write_plots)
from posereg.settings import load_params
from posereg.stage import atomic_dir, atomic_file, run_stage


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", default="params.yaml", help="DVC's own file (not passed by dvc.yaml); the DAG resolves it too")
    ap.add_argument("--results", required=True, help="results/variants/<variant>/seed<s>/ and results/<baseline>/")
    ap.add_argument("--live", required=True, help="dvclive/<variant>/seed<s>/ (training curves)")
    ap.add_argument("--models", required=True, help="models/<variant>/seed<s>/model.pt (feature visualisations)")
    ap.add_argument("--capture", required=True, help="the capture stage's capture.json")
    ap.add_argument("--sfm", required=True, help="the sfm stage's sfm.json")
    ap.add_argument("--split", required=True, help="the split stage's split.json")
    ap.add_argument("--frames", required=True, help="the crop_resize stage's folder (depth figure)")
    ap.add_argument("--variants", required=True, help="every variant's resolved settings (Protocol section)")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    inputs = Inputs(**{f.name: Path(getattr(args, f.name)) for f in fields(Inputs)})  # a flag per input
    run = load_run(Path("."), load_params(args.params), inputs)
    out = Path(args.out)
    found = findings(run)
    with atomic_dir(out / "figures") as figs:
        figures = draw_figures(run, figs)
        text = build_report(Path("."), run, figures, figs, found)
        page = to_html(text, figs)
    with atomic_dir(out / "plots") as tmp:
        write_plots(run, found, tmp)
    with atomic_file(out / "report.md") as tmp:
        tmp.write_text(text)
    with atomic_file(out / "report.html") as tmp:
        tmp.write_text(page)
    with atomic_file(out / "metrics.csv") as tmp:
        write_metrics_csv(run, tmp)
    with atomic_file(out / "metrics.json") as tmp:
        write_metrics_json(run, tmp)
    with atomic_file(out / "headline.json") as tmp:
        write_headline_json(run, found, tmp)
    print(f"report: {out / 'report.md'} with {len(run.methods)} methods and {len(figures)} figures")


if __name__ == "__main__":
    run_stage(main)
