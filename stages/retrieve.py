"""retrieve: nearest-neighbour baseline; each test image takes the pose of its most similar training images."""

import argparse
from pathlib import Path

from posereg import io
from posereg.baselines import parse_baseline_args, score
from posereg.baselines.retrieval import run_retrieve
from posereg.settings import load_params, Retrieve
from posereg.stage import atomic_dir, run_stage


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--frames", required=True)
    args, split, scoring = parse_baseline_args(ap)
    settings = Retrieve.of(load_params(args.params))
    found = run_retrieve(Path(args.frames) / "frames", split, settings)
    table, metrics = score(split, found.centres, found.quats, scoring)
    with atomic_dir(args.out) as tmp:
        io.write_results(tmp, table, metrics)
    print(f"retrieve: median {metrics['position_error_median']:.4f} {split.units}, "
          f"{metrics['rotation_error_deg_median']:.3f} deg over {metrics['count']} test images "
          f"({settings.descriptor}, k={settings.k})")


if __name__ == "__main__":
    run_stage(main)
