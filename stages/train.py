"""train@<variant>-<seed>: fit one model variant with one training seed; weights to models/<variant>/seed<seed>."""

import argparse
import time
from pathlib import Path

import torch

from posereg import io
from posereg.data import PIXELS
from posereg.io import TIMING
from posereg.params import Section
from posereg.settings import load_params
from posereg.stage import atomic_dir, run_stage
from posereg.training import (Trainer, checkpoint, init_distributed, prepare_data, read_variant_settings,
                              resolve_variant)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--variant", required=True)
    ap.add_argument("--seed", type=int, default=0, help="training seed (one of params.yaml's seeds)")
    ap.add_argument("--params", default="params.yaml")
    ap.add_argument("--settings", default=None,
                    help="data/variants/<variant>.json (the variants stage); default: resolved from --params")
    ap.add_argument("--split", required=True)
    ap.add_argument("--frames", required=True)
    ap.add_argument("--labels", required=True)
    ap.add_argument("--stats", required=True)
    ap.add_argument("--out", required=True, help="the model's folder (dvc.yaml: models/<variant>/seed<seed>)")
    ap.add_argument("--live", required=True, help="the DVCLive folder (dvc.yaml: dvclive/<variant>/seed<seed>)")
    ap.add_argument("--resume-dir", required=True, help="per-epoch resume state (git- and DVC-ignored)")
    args = ap.parse_args()
    from dvclive import Live

    if args.settings:
        arch, options, cfg = read_variant_settings(args.settings)
    else:
        arch, options, cfg = resolve_variant(load_params(args.params), args.variant)
    seed = Section({"seed": args.seed}, "--seed").integer("seed", min=0)
    train = io.read_table(Path(args.split) / "train.csv", ["image", "sequence", *io.POSE_COLUMNS])
    stats = io.read_json(args.stats)
    data = prepare_data(train, Path(args.frames), Path(args.labels), stats, cfg)
    init_distributed()
    trainer = Trainer(arch, options, cfg, data, seed, args.variant)
    resume = Path(args.resume_dir) / f"{args.variant}-seed{seed}.pt"
    out = Path(args.out)
    if trainer.rank != 0:  # under torchrun only rank 0 logs and writes
        trainer.fit(None, None)
        return
    with atomic_dir(args.live) as live_dir, atomic_dir(out) as tmp:
        with Live(dir=str(live_dir), dvcyaml=False, save_dvc_exp=False, report=None) as live:
            started = time.monotonic()
            model = trainer.fit(live, resume)
            for key, value in trainer.summary().items():
                live.summary[key] = value
        # the wall time, apart from the summary so that the summary is the same bytes on every run (a
        # resumed run's time is its last part's): what a claim's plan of more seeds costs here
        io.write_json({"seconds": round(time.monotonic() - started, 1)}, live_dir / TIMING)
        extra = {"in_channels": int(data.images.shape[1]), "image_size": cfg.image_size,
                 "load_size": cfg.image_size + cfg.random_crop, "stats": stats,
                 "sequence_window": trainer.window, "pixels": PIXELS, "target": trainer.pose_target.to_dict()}
        torch.save(checkpoint(model, args.variant, arch, options, cfg, extra), tmp / "model.pt")
    resume.unlink(missing_ok=True)
    print(f"train@{args.variant}-{seed}: {arch} trained on {len(train)} images -> {out / 'model.pt'}")


if __name__ == "__main__":
    run_stage(main)
