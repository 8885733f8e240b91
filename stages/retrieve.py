"""retrieve: nearest-neighbour baseline; each test image takes the pose of its most similar training images."""

import argparse
from pathlib import Path

from posereg import io
from posereg.baselines import read_split, score
from posereg.baselines.retrieval import read_settings, run_retrieve
from posereg.metrics import read_euler_frame, read_resolved_thresholds, sphere_target
from posereg.params import Section, load_params
from posereg.stage import atomic_dir, run_stage


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--frames", default="data/frames")
    ap.add_argument("--train", default="data/split/train.csv")
    ap.add_argument("--test", default="data/split/test.csv")
    ap.add_argument("--scoring", default="data/scoring.json", help="the thresholds (the scoring stage)")
    ap.add_argument("--stats", default="data/standardized/stats.json")
    ap.add_argument("--capture", default="data/raw/capture.json")
    ap.add_argument("--out", default="results/retrieve")
    args = ap.parse_args()
    params = load_params(args.params)
    cfg = Section.of(params, "retrieve")
    options = read_settings(cfg)
    split = read_split(args.train, args.test, args.stats)
    thresholds = read_resolved_thresholds(args.scoring)
    found = run_retrieve(Path(args.frames) / "frames", split, **options)
    table, metrics = score(split, found.centres, found.quats, thresholds, sphere_target(io.read_json(args.capture)),
                           read_euler_frame(args.scoring))
    with atomic_dir(args.out) as tmp:
        io.write_results(tmp, table, metrics)
    print(f"retrieve: median {metrics['position_error_median']:.4f} {split.units}, "
          f"{metrics['rotation_error_deg_median']:.3f} deg over {metrics['count']} test images "
          f"({options['descriptor']}, k={options['k']})")


if __name__ == "__main__":
    run_stage(main)
