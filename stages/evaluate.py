"""evaluate@<variant>-<seed>: predict the test split, de-standardise, write predictions and metrics."""

import argparse
from pathlib import Path

from posereg import io
from posereg.data import centre_crop, load_depths
from posereg.inference import load_checkpoint, load_size, model_images, predict_depth, predict_standardized, to_real_units
from posereg.metrics import depth_metrics, predictions_table, read_resolved_thresholds, score, sphere_target
from posereg.params import run_dir
from posereg.poses import PoseStats
from posereg.stage import atomic_dir, run_stage

DEPTH_EXAMPLES = 3


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--variant", required=True)
    ap.add_argument("--seed", type=int, default=0, help="the training seed, for the default paths")
    ap.add_argument("--model", default=None, help="default models/<variant>/seed<seed>/model.pt")
    ap.add_argument("--test", default="data/split/test.csv")
    ap.add_argument("--scoring", default="data/scoring.json", help="the thresholds (the scoring stage)")
    ap.add_argument("--frames", default="data/frames")
    ap.add_argument("--stats", default="data/standardized/stats.json")
    ap.add_argument("--capture", default="data/raw/capture.json")
    ap.add_argument("--out", default=None, help="default results/<variant>/seed<seed>")
    args = ap.parse_args()
    stats = PoseStats.from_dict(io.read_json(args.stats))
    thresholds = read_resolved_thresholds(args.scoring)
    model, ckpt = load_checkpoint(args.model or run_dir("models", args.variant, args.seed) / "model.pt", args.variant)
    test = io.read_table(args.test, ["image", "sequence", *io.POSE_COLUMNS])
    names = test["image"].tolist()
    frames = Path(args.frames)
    images = model_images(ckpt, [io.resolve_inside(frames / "frames", n) for n in names])
    pred_pos, pred_q = to_real_units(predict_standardized(model, images, test["sequence"].to_numpy()), stats)
    ref_pos = stats.destandardize(test[io.POSITION].to_numpy())
    table = predictions_table(names, pred_pos, pred_q, ref_pos, test[io.QUATERNION].to_numpy())
    metrics = score(table, thresholds, stats.units, sphere_target(io.read_json(args.capture)))
    with atomic_dir(args.out or run_dir("results", args.variant, args.seed)) as tmp:
        (tmp / "depth").mkdir()  # predicted depth examples; stays empty for pose-only models
        if getattr(model, "predicts_depth", False) and (frames / "depth").is_dir():
            max_mm = ckpt["train"]["depth_max_mm"]
            pred = predict_depth(model, images, max_mm)
            ref = load_depths(frames / "depth", names, load_size(ckpt), max_mm)
            ref = centre_crop(ref, ckpt["image_size"]).numpy()[:, 0] * max_mm
            metrics.update(depth_metrics(pred, ref))
            for name, d in list(zip(names, pred))[:DEPTH_EXAMPLES]:
                io.write_depth(d, tmp / "depth" / name)
        io.write_results(tmp, table, metrics)
    print(f"evaluate@{args.variant}-{args.seed}: median {metrics['position_error_median']:.3f} {stats.units}, "
          f"{metrics['rotation_error_deg_median']:.2f} deg over {metrics['count']} test images")


if __name__ == "__main__":
    run_stage(main)
