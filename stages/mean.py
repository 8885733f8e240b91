"""mean: the chance baseline; every test image gets the training split's mean pose."""

import argparse

import numpy as np

from posereg import io
from posereg.baselines import read_split, score
from posereg.chance import mean_pose
from posereg.metrics import read_euler_frame, read_resolved_thresholds, sphere_target
from posereg.stage import atomic_dir, run_stage


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--train", default="data/split/train.csv")
    ap.add_argument("--test", default="data/split/test.csv")
    ap.add_argument("--scoring", default="data/scoring.json", help="the thresholds (the scoring stage)")
    ap.add_argument("--stats", default="data/standardized/stats.json")
    ap.add_argument("--capture", default="data/raw/capture.json")
    ap.add_argument("--out", default="results/mean")
    args = ap.parse_args()
    split = read_split(args.train, args.test, args.stats)
    thresholds = read_resolved_thresholds(args.scoring)
    centre, quat = mean_pose(split.train_centres, split.train_quats)
    n = len(split.test_names)
    table, metrics = score(split, np.tile(centre, (n, 1)), np.tile(quat, (n, 1)), thresholds,
                           sphere_target(io.read_json(args.capture)), read_euler_frame(args.scoring))
    with atomic_dir(args.out) as tmp:
        io.write_results(tmp, table, metrics)
    print(f"mean: median {metrics['position_error_median']:.4f} {split.units}, "
          f"{metrics['rotation_error_deg_median']:.3f} deg over {metrics['count']} test images")


if __name__ == "__main__":
    run_stage(main)
