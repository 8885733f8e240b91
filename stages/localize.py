"""localize: structure-based baseline; a SIFT map of the training images, test images localised in it."""

import argparse
from pathlib import Path

import numpy as np

from posereg import io
from posereg.baselines import read_split, run_localize, score
from posereg.metrics import read_thresholds, sphere_target
from posereg.params import Section, load_params
from posereg.stage import atomic_dir, run_stage


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--camera", default="data/frames/camera.json")
    ap.add_argument("--database", default="data/labels/database.db")
    ap.add_argument("--train", default="data/split/train.csv")
    ap.add_argument("--test", default="data/split/test.csv")
    ap.add_argument("--split-info", default="data/split/split.json", help="the split's summary: the scene's extent")
    ap.add_argument("--stats", default="data/standardized/stats.json")
    ap.add_argument("--capture", default="data/raw/capture.json")
    ap.add_argument("--out", default="results/localize")
    args = ap.parse_args()
    params = load_params(args.params)
    cfg = Section.of(params, "localize")
    options = dict(
        min_tri_angle_deg=cfg.number("min_tri_angle_deg", min=0.0),
        max_reprojection_error_px=cfg.number("max_reprojection_error_px", min=0.0, exclusive=True),
        ratio=cfg.number("ratio", min=0.0, max=1.0, exclusive=True),
        max_error_px=cfg.number("max_error_px", min=0.0, exclusive=True),
        min_inliers=cfg.integer("min_inliers", min=4),
        seed=cfg.integer("seed", min=0),
    )
    split = read_split(args.train, args.test, args.stats)
    thresholds = read_thresholds(Section.of(params, "evaluate"), split.units,
                                 io.read_json(args.split_info).get("extent"))
    target = sphere_target(io.read_json(args.capture))
    if not Path(args.database).exists():
        # Tracker-labelled data (ultrasound) has no SfM features to build a map from: every
        # test image is a failure of this method, reported as such rather than left out.
        nan = np.full((len(split.test_names), 4), np.nan)
        table, metrics = score(split, nan[:, :3], nan, thresholds, target)
        metrics.update(applicable=False, note=f"no SfM feature database ({args.database}): labels are not from SfM")
        scene = None
    else:
        found, scene = run_localize(Path(args.database), io.read_camera(args.camera), split, **options)
        table, metrics = score(split, found.centres, found.quats, thresholds, target)
        metrics.update(applicable=True, map_points=scene.num_points, map_images=len(scene.names),
                       inliers_median=float(np.median(found.num_inliers)))
    with atomic_dir(args.out) as tmp:
        io.write_results(tmp, table, metrics)
    print(f"localize: median {metrics['position_error_median']:.4f} {split.units}, "
          f"{metrics['rotation_error_deg_median']:.3f} deg, {metrics['failed']} of {metrics['count']} failed "
          + (f"(map of {scene.num_points} points from {len(scene.names)} training images)" if scene else "(not applicable)"))


if __name__ == "__main__":
    run_stage(main)
