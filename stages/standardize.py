"""standardize: z-score positions per axis (statistics saved; or leave them raw), unit quaternions with qw >= 0."""

import argparse
from pathlib import Path

from posereg import io
from posereg.params import Section, load_params
from posereg.poses import METHODS, axis_noise, standardize_table
from posereg.stage import atomic_dir, run_stage


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--labels", default="data/labels")
    ap.add_argument("--out", default="data/standardized")
    args = ap.parse_args()
    section = Section.of(load_params(args.params), "standardize")
    method = section.choice("method", METHODS)
    min_relative_spread = section.number("min_relative_spread", min=0.0, max=1.0)
    min_spread_over_noise = section.number("min_spread_over_noise", min=0.0)
    labels = Path(args.labels)
    table = io.read_table(labels / "poses.csv", ["image", "sequence", "t", "registered", *io.POSE_COLUMNS])
    table["registered"] = table["registered"].astype(bool)
    io.check_poses(table, labels / "poses.csv", table["registered"])
    sfm = io.read_json(labels / "sfm.json")
    noise = axis_noise(sfm.get("label_error"))
    out, stats = standardize_table(table, sfm["units"], method, min_relative_spread, noise, min_spread_over_noise)
    with atomic_dir(args.out) as tmp:
        io.write_table(out, tmp / "poses.csv")
        io.write_json(stats.to_dict(), tmp / "stats.json")
    print(f"standardize ({method}): {int(table['registered'].sum())} poses; axes of zero or noise-level spread, centred only: "
          f"{stats.constant_axes or 'none'}")


if __name__ == "__main__":
    run_stage(main)
