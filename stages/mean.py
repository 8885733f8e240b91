"""mean: the chance baseline; every test image gets the training split's mean pose."""

import argparse

import numpy as np

from posereg import io
from posereg.baselines import parse_baseline_args, score
from posereg.chance import mean_pose
from posereg.stage import atomic_dir, run_stage


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    args, split, scoring = parse_baseline_args(ap)
    centre, quat = mean_pose(split.train_centres, split.train_quats)
    n = len(split.test_names)
    table, metrics = score(split, np.tile(centre, (n, 1)), np.tile(quat, (n, 1)), scoring)
    with atomic_dir(args.out) as tmp:
        io.write_results(tmp, table, metrics)
    print(f"mean: median {metrics['position_error_median']:.4f} {split.units}, "
          f"{metrics['rotation_error_deg_median']:.3f} deg over {metrics['count']} test images")


if __name__ == "__main__":
    run_stage(main)
