"""sfm: label frames with pycolmap SfM poses (or pass the capture's own poses through) into data/labels."""

import argparse
from pathlib import Path

import numpy as np

from posereg import io
from posereg.errors import PoseregError
from posereg.settings import load_params, Sfm
from posereg.sfm import align_to_reference, run_sfm
from posereg.stage import atomic_dir, run_stage


def label_with_sfm(cfg: Sfm, frames: Path, capture: dict, table, out: Path) -> dict:
    names = table["image"].tolist()
    camera = io.read_camera(frames / "camera.json")
    result = run_sfm(frames / "frames", names, camera, out, cfg.features, intrinsics=io.frame_cameras(table, camera))
    min_fraction = cfg.min_registered_fraction
    if result.num_registered < min_fraction * result.num_images:
        raise PoseregError(
            f"sfm: registered {result.num_registered} of {result.num_images} images "
            f"({result.num_registered / result.num_images:.0%}); expected at least "
            f"sfm.min_registered_fraction = {min_fraction:.0%}"
        )
    centres, quats = result.centres, result.quats
    info = {"source": "sfm", "units": "sfm", "label_error": None, "image_size": [camera["width"], camera["height"]]}
    if cfg.align_to_ground_truth and capture.get("has_ground_truth"):
        ref_c = dict(zip(names, table[io.POSITION].to_numpy()))
        ref_q = dict(zip(names, table[io.QUATERNION].to_numpy()))
        aligned = align_to_reference(result, ref_c, ref_q)
        centres, quats = aligned.centres, aligned.quats
        info.update(units=capture["units"], label_error=aligned.error,
                    sim3={"scale": aligned.scale, "rotation": aligned.rotation.tolist(),
                          "translation": aligned.translation.tolist()})
    table[io.POSITION] = centres
    table[io.QUATERNION] = quats
    table["source"] = "sfm"
    table["registered"] = result.registered
    info.update(
        total=result.num_images, registered=result.num_registered,
        unregistered=[n for n, r in zip(names, result.registered) if not r],
        points=result.num_points3d, mean_reprojection_error=result.mean_reprojection_error,
        models=result.num_models, matching=cfg.matching, mapped=int(result.mapped.sum()),
    )
    return info


def pass_through_known(capture: dict, table, path: Path) -> dict:
    """The capture's own poses (a tracker, a calibration, a NeRF file, a renderer) as the labels."""
    finite = np.isfinite(table[io.POSE_COLUMNS].to_numpy(dtype=float)).all(axis=1)
    io.check_poses(table, path, finite)
    table["source"] = "known"
    table["registered"] = finite
    return {"source": "known", "origin": capture.get("pose_origin"), "units": capture["units"], "total": len(table),
            "registered": int(finite.sum()),
            "unregistered": table.loc[~finite, "image"].tolist(),
            "label_error": capture.get("label_error")}  # a simulated tracker's noise against the true poses


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--frames", required=True)
    ap.add_argument("--capture", required=True)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    cfg = Sfm.of(load_params(args.params))
    frames = Path(args.frames)
    capture = io.read_json(args.capture)
    table = io.read_table(frames / "frames.csv", ["image", "sequence", "t", *io.POSE_COLUMNS])
    with atomic_dir(args.out) as tmp:
        use_sfm = cfg.labels == "sfm"
        if capture.get("labels") == "known" and not use_sfm:
            info = pass_through_known(capture, table, frames / "frames.csv")
        else:
            info = label_with_sfm(cfg, frames, capture, table, tmp)
        # what the capture was, for later stages' messages: an import's path, a synthetic source's name
        info["capture"] = capture["path"] if "path" in capture else capture["source"]
        io.write_table(table, tmp / "poses.csv")
        io.write_json(info, tmp / "sfm.json")
    print(f"sfm: {info['registered']}/{info['total']} frames labelled ({info.get('origin') or info['source']})")


if __name__ == "__main__":
    run_stage(main)
