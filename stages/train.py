"""train@<variant>: fit one model variant on the training split; weights to models/<variant>."""

import argparse
from pathlib import Path

import torch

from posereg import io
from posereg.data import load_images, pose_targets
from posereg.params import Section, load_params
from posereg.stage import atomic_dir, run_stage
from posereg.training import checkpoint, resolve_variant, train_model


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--variant", required=True)
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--split", default="data/split")
    ap.add_argument("--frames", default="data/frames")
    ap.add_argument("--stats", default="data/standardized/stats.json")
    ap.add_argument("--out", default=None, help="default models/<variant>")
    ap.add_argument("--live", default=None, help="default dvclive/<variant>")
    args = ap.parse_args()
    from dvclive import Live

    params = load_params(args.params)
    arch, options, cfg = resolve_variant(params, args.variant)
    seed = Section({"seed": params.get("seed")}, "params").integer("seed", min=0)
    train = io.read_table(Path(args.split) / "train.csv", ["image", *io.POSE_COLUMNS])
    frames = Path(args.frames)
    images = load_images(frames / "frames", train["image"].tolist(), cfg.image_size)
    stats = io.read_json(args.stats)
    out = Path(args.out or f"models/{args.variant}")
    with atomic_dir(args.live or f"dvclive/{args.variant}") as live_dir, atomic_dir(out) as tmp:
        with Live(dir=str(live_dir), dvcyaml=False, save_dvc_exp=False, report=None) as live:
            model = train_model(arch, options, cfg, images, pose_targets(train), seed, live, args.variant)
        extra = {"in_channels": int(images.shape[1]), "image_size": cfg.image_size, "stats": stats}
        torch.save(checkpoint(model, args.variant, arch, options, cfg, extra), tmp / "model.pt")
    print(f"train@{args.variant}: {arch} trained on {len(train)} images -> {out / 'model.pt'}")


if __name__ == "__main__":
    run_stage(main)
