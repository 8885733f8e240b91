"""scoring: the evaluate thresholds resolved to the data's units and the scene's extent, to data/scoring.json.

Every stage that scores a method (evaluate, mean, localize, retrieve) reads this one file, not the
params: they apply the same bounds and the same frame for the ultrasound PoseNet thesis's Euler distance (the training
split's mean rotation), and a change of evaluate.angle_error (which only the report uses)
re-scores nothing.
"""

import argparse

from posereg import io
from posereg.chance import chordal_mean_quaternion
from posereg.metrics import resolve_thresholds
from posereg.settings import Evaluate, load_params
from posereg.stage import atomic_file, run_stage


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--stats", required=True, help="the data's units")
    ap.add_argument("--split-info", required=True, help="the split's summary: the scene's extent")
    ap.add_argument("--train", required=True, help="the training rotations: the Euler distance's frame")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    train = io.read_table(args.train, ["image", *io.QUATERNION])
    resolved = resolve_thresholds(Evaluate.of(load_params(args.params)), io.read_json(args.stats)["units"],
                                  io.read_json(args.split_info).get("extent"),
                                  chordal_mean_quaternion(train[io.QUATERNION].to_numpy()))
    with atomic_file(args.out) as tmp:
        io.write_json(resolved, tmp)
    print(f"scoring: {len(resolved['thresholds'])} thresholds in {resolved['units']} -> {args.out}")


if __name__ == "__main__":
    run_stage(main)
