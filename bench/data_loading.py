"""Data-loading wait as a share of training step time (target <= 5 %).

posereg decodes every frame once into a uint8 tensor before training; a step only indexes it
and scales to [0, 1]. This measures, inside the real training loop, the time spent assembling
batches against the whole step, and beside it the share a loader that decodes PNGs from disk
per step would cost.

    python bench/data_loading.py [--size 96] [--batch 8] [--frames 40]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from posereg import io
from posereg.capture.room import render_room
from posereg.data import load_images
from posereg.training import TrainData, Trainer

from train_throughput import config


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", type=int, default=96)
    ap.add_argument("--batch", type=int, default=8)
    ap.add_argument("--frames", type=int, default=40)
    args = ap.parse_args()
    room = render_room(frames=args.frames, width=320, height=240, trajectory="handheld", seed=0, fov_deg=70.0)
    with tempfile.TemporaryDirectory() as tmp:
        names = [f"{i:06d}.png" for i in range(args.frames)]
        for name, img in zip(names, room.images):
            io.write_image(img, Path(tmp) / name)
        t = time.perf_counter()
        images = load_images(Path(tmp), names, args.size)
        decode_per_image = (time.perf_counter() - t) / args.frames
    q = room.quats.astype(np.float32)
    data = TrainData(images, __import__("torch").from_numpy(np.hstack([room.centres.astype(np.float32), q])),
                     np.zeros(args.frames, int))
    trainer = Trainer("posenet", {"norm": "batch"}, config(args.size, args.batch, "auto"), data, seed=0)
    waited = []
    real_batch = trainer.batches.tensors

    def timed_batch(samples, train=True):
        t0 = time.perf_counter()
        out = real_batch(samples, train)
        waited.append(time.perf_counter() - t0)
        return out

    trainer.batches.tensors = timed_batch
    trainer.run_epoch()  # warm-up
    waited.clear()
    t = time.perf_counter()
    trainer.run_epoch()
    total = time.perf_counter() - t
    steps = len(waited)
    share = sum(waited) / total
    print(f"{steps} steps of batch {args.batch} at {args.size} px: step {total / steps * 1000:.1f} ms, "
          f"batch assembly {sum(waited) / steps * 1000:.2f} ms")
    print(f"data-loading share (preloaded tensors): {100 * share:.2f} % (target <= 5 %)")
    per_step_decode = decode_per_image * args.batch
    print(f"for reference, decoding PNGs per step would add {per_step_decode * 1000:.1f} ms: "
          f"{100 * per_step_decode / (total / steps + per_step_decode):.1f} % of a step")


if __name__ == "__main__":
    main()
