"""localize: structure-based baseline; a SIFT map of the training images, test images localised in it."""

import argparse
from pathlib import Path

import numpy as np

from posereg import io
from posereg.baselines import parse_baseline_args, score
from posereg.baselines.localization import NOT_APPLICABLE, run_localize
from posereg.settings import load_params, Localize, Sfm
from posereg.stage import atomic_dir, run_stage


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--frames", required=True, help="frames/ and camera.json (no camera.json: not applicable)")
    ap.add_argument("--labels", required=True, help="the sfm stage's output: its database.db, where SfM ran")
    args, split, scoring = parse_baseline_args(ap)
    params = load_params(args.params)
    settings, features = Localize.of(params), Sfm.of(params).features
    frames, database = Path(args.frames), Path(args.labels) / "database.db"
    if not (frames / "camera.json").exists():
        # No map can be built: the method is reported as not applicable, not as failing every image.
        nan = np.full((len(split.test_names), 4), np.nan)
        table, metrics = score(split, nan[:, :3], nan, scoring)
        metrics.update(applicable=False, note=NOT_APPLICABLE)
        message = f"localize: not applicable ({NOT_APPLICABLE})"
    else:
        camera = io.read_camera(frames / "camera.json")
        intrinsics = io.frame_cameras(io.read_table(frames / "frames.csv"), camera)
        from_sfm = database.exists()
        found, scene = run_localize(database if from_sfm else None, camera, split, settings, image_dir=frames / "frames",
                                    features=features, intrinsics=intrinsics)
        table, metrics = score(split, found.centres, found.quats, scoring)
        metrics.update(applicable=True, map_points=scene.num_points, map_images=len(scene.names),
                       map_features="sfm stage" if from_sfm else "extracted here (labels not from SfM)",
                       inliers_median=float(np.median(found.num_inliers)))
        message = (f"localize: median {metrics['position_error_median']:.4f} {split.units}, "
                   f"{metrics['rotation_error_deg_median']:.3f} deg, {metrics['failed']} of {metrics['count']} failed "
                   f"(map of {scene.num_points} points from {len(scene.names)} training images)")
    with atomic_dir(args.out) as tmp:
        io.write_results(tmp, table, metrics)
    print(message)


if __name__ == "__main__":
    run_stage(main)
