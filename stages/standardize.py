"""standardize: z-score positions per axis (statistics saved; or leave them raw), unit quaternions with qw >= 0."""

import argparse
from pathlib import Path

from posereg import io
from posereg.poses import axis_noise, rotation_noise, standardize_table
from posereg.settings import load_params, Standardize
from posereg.stage import atomic_dir, run_stage


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--labels", required=True)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    cfg = Standardize.of(load_params(args.params))
    labels = Path(args.labels)
    table = io.read_table(labels / "poses.csv", ["image", "sequence", "t", "registered", *io.POSE_COLUMNS])
    table["registered"] = table["registered"].astype(bool)
    io.check_poses(table, labels / "poses.csv", table["registered"])
    sfm = io.read_json(labels / "sfm.json")
    out, stats = standardize_table(table, sfm["units"], cfg, axis_noise(sfm.get("label_error")),
                                   capture=sfm["capture"],
                                   rotation_noise_deg=rotation_noise(sfm.get("label_error")))
    with atomic_dir(args.out) as tmp:
        io.write_table(out, tmp / "poses.csv")
        io.write_json(stats.to_dict(), tmp / "stats.json")
    print(f"standardize ({cfg.method}): {int(table['registered'].sum())} poses; axes of zero or noise-level spread, "
          f"centred only: {stats.constant_axes or 'none'}")


if __name__ == "__main__":
    run_stage(main)
