"""report: reports/report.md and a self-contained report.html, with figures and lineage."""

import argparse
from pathlib import Path

from posereg import io
from posereg.evaluation import read_combinations
from posereg.figures import (accumulated_error, depth_pairs, error_cdfs, image_grid, per_axis, top_view,
                             training_curves)
from posereg.inference import load_checkpoint
from posereg.metrics import headline_keys, read_angle_error, read_thresholds
from posereg.params import Section, load_params, read_seeds, run_dir
from posereg.protocols import report_part
from posereg.report import (build_report, depth_examples, load_methods, method_axis_errors, not_applicable, to_html,
                            write_metrics_csv, write_metrics_json)
from posereg.stage import atomic_dir, atomic_file, run_stage
from posereg.visualize import maximize_activation


def feature_images(cfg: Section, variants: list[str], seed: int, models_dir: Path) -> list[tuple[str, object]]:
    images = []
    for i, entry in enumerate(cfg.get("visualize")):
        item = Section(entry, f"report.visualize[{i}]")
        variant = item.choice("variant", variants)
        model, ckpt = load_checkpoint(run_dir(models_dir, variant, seed) / "model.pt", variant)
        for channel in item.get("channels", [0]):
            img = maximize_activation(model, item.get("layer"), int(channel), ckpt["image_size"], ckpt["in_channels"],
                                      steps=cfg.integer("visualize_steps", min=1))
            images.append((f"{variant} {item.get('layer')}[{channel}]", img))
    return images


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--results", default="results", help="results/variants/<variant>/seed<s>/ and results/<baseline>/")
    ap.add_argument("--live", default="dvclive", help="dvclive/<variant>/seed<s>/ (training curves)")
    ap.add_argument("--models", default="models", help="models/<variant>/seed<s>/model.pt (feature visualisations)")
    ap.add_argument("--capture", default="data/raw/capture.json")
    ap.add_argument("--sfm", default="data/labels/sfm.json")
    ap.add_argument("--split", default="data/split/split.json")
    ap.add_argument("--frames", default="data/frames")
    ap.add_argument("--variants", default="data/variants", help="every variant's resolved settings (Protocol section)")
    ap.add_argument("--out", default="reports")
    args = ap.parse_args()
    params = load_params(args.params)
    cfg = Section.of(params, "report")
    models = Section.of(params, "models")
    variants = {name: models.section(name).get("arch", name) for name in models.data}
    parts = {name: models.section(name).get("part") for name in models.data if models.section(name).get("part", "both") != "both"}
    # a combination is of its position part's family (figures.FAMILIES)
    variants |= {name: variants[pos] for name, (pos, _) in read_combinations(params).items()}
    seeds = read_seeds(params)
    capture = io.read_json(args.capture)
    units = capture["units"]
    split = io.read_json(args.split)
    thresholds = read_thresholds(Section.of(params, "evaluate"), units, split.get("extent"))
    baselines = list(cfg.get("baselines"))
    methods = load_methods(Path(args.results), variants, baselines, Path(args.live), seeds, thresholds, parts,
                           Path(args.models))
    out = Path(args.out)
    with atomic_dir(out / "figures") as figs:
        figures = []

        def add(name: str, caption: str) -> None:
            figures.append((caption, f"figures/{name}"))

        error_cdfs(methods, units, figs / "error_cdf.png")
        add("error_cdf.png", "Error CDFs on the test split")
        per_axis(methods, units, figs / "per_axis.png")
        add("per_axis.png", "Each axis along the test sequence: predictions against the reference (seed 001 Fig 5.3)")
        top_view(methods, units, figs / "top_view.png")
        add("top_view.png", "Top view of the test trajectory (seed 001 Fig 5.13)")
        accumulated_error(methods, {m.name: method_axis_errors(m) for m in methods}, units, figs / "accumulated_error.png")
        add("accumulated_error.png", "Accumulated absolute error per axis along the test sequence (seed 001 Fig 5.4)")
        if training_curves(methods, figs / "training_curves.png"):
            add("training_curves.png", "Training curves per variant (dvclive)")
        depth_rows = depth_examples(methods, Path(args.frames))
        if depth_rows:
            depth_pairs(depth_rows, figs / "depth.png")
            add("depth.png", "Depth predictions beside the ground truth (seed 001 Fig 5.5)")
        features = feature_images(cfg, list(models.data), seeds[0], Path(args.models))
        if features:
            image_grid(features, figs / "features.png")
            add("features.png", "Inputs that maximally activate chosen filters and capsules (seed 002 §5.1.1)")
        protocol = cfg.get("protocol")
        text = build_report(Path("."), params, capture, io.read_json(args.sfm),
                            split, methods, figures, not_applicable(Path(args.results), baselines),
                            report_part(Path("."), protocol, params, Path(args.variants)) if protocol else None)
        page = to_html(text, figs)
    with atomic_file(out / "report.md") as tmp:
        tmp.write_text(text)
    with atomic_file(out / "report.html") as tmp:
        tmp.write_text(page)
    with atomic_file(out / "metrics.csv") as tmp:
        write_metrics_csv(methods, tmp)
    with atomic_file(out / "metrics.json") as tmp:
        write_metrics_json(methods, headline_keys(thresholds, read_angle_error(Section.of(params, "evaluate"))), tmp)
    print(f"report: {out / 'report.md'} with {len(methods)} methods and {len(figures)} figures")


if __name__ == "__main__":
    run_stage(main)
