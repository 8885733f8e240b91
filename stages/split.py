"""split: train/test split of the registered frames (70/30 by default)."""

import argparse
from pathlib import Path

from posereg import io
from posereg.data import split_table
from posereg.poses import PoseStats, split_closeness
from posereg.settings import load_params, Split
from posereg.stage import atomic_dir, run_stage


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--poses", required=True)
    ap.add_argument("--stats", required=True)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    settings = Split.of(load_params(args.params))
    table = io.read_table(Path(args.poses), ["image", "sequence", "t", "registered", *io.POSE_COLUMNS])
    train, test, summary = split_table(table, settings)
    stats = PoseStats.from_dict(io.read_json(args.stats))
    summary["units"] = stats.units
    summary["constant_position_axes"] = stats.constant_axes
    summary.update(split_closeness(stats.destandardize(train[io.POSITION].to_numpy()), train[io.QUATERNION].to_numpy(),
                                   stats.destandardize(test[io.POSITION].to_numpy()), test[io.QUATERNION].to_numpy()))
    with atomic_dir(args.out) as tmp:
        io.write_table(train, tmp / "train.csv")
        io.write_table(test, tmp / "test.csv")
        io.write_json(summary, tmp / "split.json")
    print(f"split: {summary['train']} train, {summary['test']} test ({summary['strategy']})")


if __name__ == "__main__":
    run_stage(main)
