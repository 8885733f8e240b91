"""PoseNet training throughput: posereg's training path (channels-last + bf16 autocast where the
CPU or GPU supports it, fused optimiser, data decoded once) against a plain PyTorch GoogLeNet loop
written the obvious way (fp32, NCHW), same batch and input size, measured side by side in one run.

The two loops take turns, a few steps each, for several rounds; the ratio printed is the median of
the per-round ratios, so a neighbour loading this shared machine slows both sides of a round alike.
By default at params.yaml's input size and batch (train.image_size, train.batch_size). Beside it,
the CPU's own ceiling for what bf16 can give: a large matmul's bf16 / fp32 speed ratio.

With --accuracy it also trains posenet_bn on a small synthetic room under fp32 and bf16 for
several seeds, the same seeds under both, and tests the paired differences of the final test errors.

With --processes it asks whether two trainings at once beat one on this CPU: for each params.yaml
variant named, at its own input size and batch, the total training images/s of one process on 2
threads against two processes on 1 thread each, running at the same time, in alternating rounds.

    python bench/train_throughput.py [--size 64] [--batch 32] [--rounds 6] [--steps 3] [--accuracy]
    python bench/train_throughput.py --processes posenet_bn spaceynet_v2 posecap [--rounds 3] [--window 8]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import torch

from machine import matmul_gflops
from posereg.environment import cpu_model
from posereg.models import create_model
from posereg.settings import load_params
from posereg.training import TrainConfig, TrainData, Trainer, cpu_has_bf16, deterministic_mode, pick_dtype, resolve_variant

PARAMS = Path(__file__).resolve().parents[1] / "params.yaml"


def config(size: int, batch: int, precision: str, epochs: int = 1) -> TrainConfig:
    """The train stage's config for these settings, every other key at its params.yaml default."""
    params = load_params(PARAMS)
    params["loss"] = "l2"
    params["models"] = {"bench": {"arch": "posenet", "norm": "batch"}}
    params["train"].update(epochs=epochs, batch_size=batch, image_size=size, precision=precision,
                           cudnn_benchmark=True)
    return resolve_variant(params, "bench")[2]


def random_data(n: int, size: int) -> TrainData:
    g = torch.Generator().manual_seed(0)
    q = torch.nn.functional.normalize(torch.randn(n, 4, generator=g), dim=1)
    return TrainData(torch.randint(0, 256, (n, 3, size, size), dtype=torch.uint8, generator=g),
                     torch.cat([torch.randn(n, 3, generator=g), q * q[:, :1].sign()], 1), np.zeros(n, int))


def plain_loop(data: TrainData, batch: int):
    """The obvious loop: fp32, NCHW, default optimiser, images converted per batch. Returns run(steps)."""
    torch.manual_seed(0)
    device = "cuda" if torch.cuda.is_available() else "cpu"
    model = create_model("posenet", norm="batch").to(device).train()
    opt = torch.optim.Adam(model.parameters(), lr=1e-3)
    cursor = [0]

    def step():
        start = cursor[0] % len(data.images)
        cursor[0] += batch
        x = data.images[start : start + batch].float().div(255).to(device)
        y = data.targets[start : start + batch].to(device)
        out = model(x)
        loss = (out["pose"] - y).square().sum(1).mean() + sum(w * (a - y).square().sum(1).mean() for w, a in out["aux"])
        opt.zero_grad()
        loss.backward()
        opt.step()

    def run(steps: int) -> None:
        torch.use_deterministic_algorithms(False)  # the obvious loop does not ask for determinism
        for _ in range(steps):
            step()

    return run


def posereg_loop(data: TrainData, size: int, batch: int, precision: str = "auto"):
    """posereg's Trainer, as the train stage runs it (deterministic mode included). Returns run(steps)."""
    trainer = Trainer("posenet", {"norm": "batch"}, config(size, batch, precision), data, seed=0)

    def run(steps: int) -> None:
        deterministic_mode()
        trainer.train_samples = np.arange(steps * batch)[:, None] % len(data.images)
        trainer.run_epoch()

    return run


def synchronize() -> None:
    if torch.cuda.is_available():
        torch.cuda.synchronize()


def compare(size: int, batch: int, rounds: int, steps: int) -> tuple[float, float, float]:
    """(plain img/s, posereg img/s, median per-round ratio), the two loops alternating."""
    data = random_data(batch * 4, size)
    loops = {"plain": plain_loop(data, batch), "posereg": posereg_loop(data, size, batch)}
    seconds = {name: [] for name in loops}
    for r in range(rounds + 1):  # round 0 warms up (first-call kernel selection, optimiser state)
        for name, run in loops.items():
            synchronize()
            t = time.perf_counter()
            run(steps)
            synchronize()
            if r:
                seconds[name].append(time.perf_counter() - t)
    plain, ours = np.array(seconds["plain"]), np.array(seconds["posereg"])
    return steps * batch / np.median(plain), steps * batch / np.median(ours), float(np.median(plain / ours))


def accuracy(seeds: int, epochs: int) -> None:
    """Final test error of posenet_bn trained under fp32 and bf16, the same seeds (same initial
    weights and batch order) under both, so each seed gives one paired difference."""
    from posereg.capture.room import render_room
    from posereg.geometry import rotation_error_deg
    from posereg.inference import predict_standardized
    from posereg.poses import PoseStats
    from posereg.settings import Standardize

    import cv2
    from scipy import stats as st

    room = render_room(frames=60, width=160, height=120, trajectory="handheld", seed=0, fov_deg=70.0)
    small = np.stack([cv2.resize(im, (64, 64), interpolation=cv2.INTER_AREA) for im in room.images])
    imgs = torch.from_numpy(small).permute(0, 3, 1, 2).contiguous()
    stats = PoseStats.fit(room.centres, "m", Standardize("zscore", 0.0, 0.0), None)
    targets = torch.from_numpy(np.hstack([stats.standardize(room.centres), room.quats]).astype(np.float32))
    train, test = np.arange(60) % 4 != 0, np.arange(60) % 4 == 0
    results = {}
    for precision in ("fp32", "bf16"):
        errs = []
        for seed in range(seeds):
            data = TrainData(imgs[train], targets[train], np.zeros(int(train.sum()), int))
            model = Trainer("posenet", {"norm": "batch"}, config(64, 8, precision, epochs), data, seed=seed).fit()
            model.eval()
            raw = predict_standardized(model, imgs[test])
            pos = np.linalg.norm(stats.destandardize(raw[:, :3]) - room.centres[test], axis=1)
            rot = rotation_error_deg(raw[:, 3:], room.quats[test])
            errs.append((np.median(pos), np.median(rot)))
        results[precision] = np.array(errs)
        m, s = results[precision].mean(0), results[precision].std(0, ddof=1)
        print(f"{precision}: median position error {m[0]:.3f} ± {s[0]:.3f} m, rotation {m[1]:.1f} ± {s[1]:.1f} deg "
              f"(mean ± sd over {seeds} seeds; per seed: "
              + ", ".join(f"{p:.3f} m {r:.1f}°" for p, r in results[precision]) + ")")
    diff = results["bf16"] - results["fp32"]
    for k, (name, unit) in enumerate([("position", "m"), ("rotation", "deg")]):
        p = st.ttest_rel(results["bf16"][:, k], results["fp32"][:, k]).pvalue
        print(f"bf16 - fp32 {name}: {diff[:, k].mean():+.3f} ± {diff[:, k].std(ddof=1) / np.sqrt(seeds):.3f} {unit} "
              f"(paired, mean ± s.e.), seed-to-seed sd {results['fp32'][:, k].std(ddof=1):.3f}; paired t-test p = {p:.2f}: "
              + ("no difference at the 5 % level" if p >= 0.05 else "DIFFERENT at the 5 % level"))


def worker(variant: str, threads: int, window_s: float) -> None:
    """One training process: params.yaml's ``variant`` on random images at its own size and batch, ``threads``
    torch threads; after two warm-up steps, steps for ``window_s`` seconds. Prints {"images": n, "seconds": s}."""
    torch.set_num_threads(threads)
    params = load_params(PARAMS)
    arch, options, cfg = resolve_variant(params, variant)
    data = random_data(cfg.batch_size * 8, cfg.image_size)
    if options.get("depth_weight", cfg.depth_weight):
        data.depth = torch.rand(len(data.images), 1, cfg.image_size, cfg.image_size)
    trainer = Trainer(arch, options, cfg, data, seed=0)
    deterministic_mode()
    window = trainer.window

    def steps(n: int) -> None:
        trainer.train_samples = (np.arange(n * cfg.batch_size) % (len(data.images) - window + 1))[:, None] + np.arange(window)
        trainer.run_epoch()

    steps(2)
    images, t = 0, time.perf_counter()
    while time.perf_counter() - t < window_s:
        steps(1)
        images += cfg.batch_size
    print(json.dumps({"images": images, "seconds": time.perf_counter() - t}))


def processes(variants: list[str], rounds: int, window_s: float) -> None:
    """Total images/s of 1 process x 2 threads against 2 processes x 1 thread, alternating, per variant."""
    script = [sys.executable, __file__, "--worker"]
    for variant in variants:
        totals = {"1 x 2 threads": [], "2 x 1 thread": []}
        for _ in range(rounds):
            for label, (count, threads) in {"1 x 2 threads": (1, 2), "2 x 1 thread": (2, 1)}.items():
                jobs = [subprocess.Popen([*script, variant, str(threads), str(window_s)], stdout=subprocess.PIPE, text=True)
                        for _ in range(count)]
                runs = [json.loads(job.communicate()[0].strip().splitlines()[-1]) for job in jobs]
                totals[label].append(sum(r["images"] / r["seconds"] for r in runs))
        one, two = np.median(totals["1 x 2 threads"]), np.median(totals["2 x 1 thread"])
        print(f"{variant}: 1 process x 2 threads {one:.1f} img/s, 2 processes x 1 thread {two:.1f} img/s in all, "
              f"ratio {two / one:.2f}x (median of {rounds} rounds; > 1: two at a time wins)", flush=True)


def main() -> None:
    if sys.argv[1:2] == ["--worker"]:
        return worker(sys.argv[2], int(sys.argv[3]), float(sys.argv[4]))
    train = load_params(PARAMS)["train"]
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--size", type=int, nargs="+", default=[train["image_size"]])
    ap.add_argument("--batch", type=int, nargs="+", default=[train["batch_size"]])
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--steps", type=int, default=3, help="steps of each loop per round")
    ap.add_argument("--accuracy", action="store_true")
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--epochs", type=int, default=15)
    ap.add_argument("--processes", nargs="+", metavar="VARIANT",
                    help="compare 1 process x 2 threads with 2 processes x 1 thread for these params.yaml variants")
    ap.add_argument("--window", type=float, default=8.0, help="--processes: seconds each process trains a round")
    args = ap.parse_args()
    if args.processes:
        print(f"{cpu_model()}, {torch.get_num_threads()} threads by default; 2048 x 2048 fp32 matmul "
              f"{matmul_gflops(2048, torch.float32, runs=10):.0f} GFLOP/s")
        return processes(args.processes, args.rounds, args.window)
    device = torch.device("cuda" if torch.cuda.is_available() else "cpu")
    print(f"device {device}, threads {torch.get_num_threads()}, autocast {pick_dtype('auto', device)}, "
          f"{args.rounds} rounds of {args.steps} steps per loop")
    fp32 = matmul_gflops(2048, torch.float32, runs=10)
    if device.type == "cuda" or cpu_has_bf16():
        bf16 = matmul_gflops(2048, torch.bfloat16, runs=10)
        print(f"2048 x 2048 matmul: fp32 {fp32:.0f} GFLOP/s, bf16 {bf16:.0f} GFLOP/s "
              f"({bf16 / fp32:.2f}x: the CPU's ceiling for bf16's gain)")
    else:  # emulated bf16 runs a 2048² matmul for minutes and gains nothing: posereg trains in fp32 here
        print(f"2048 x 2048 matmul: fp32 {fp32:.0f} GFLOP/s; this CPU has no bf16 instructions (AVX-512 BF16 or "
              "AMX), so bf16 can gain nothing here and both loops run fp32")
    for size in args.size:
        for batch in args.batch:
            plain, ours, ratio = compare(size, batch, args.rounds, args.steps)
            print(f"{size} px, batch {batch}: plain fp32 NCHW {plain:.1f} img/s, posereg {ours:.1f} img/s, "
                  f"ratio {ratio:.2f}x (target >= 2.5x)", flush=True)
    if args.accuracy:
        accuracy(args.seeds, args.epochs)


if __name__ == "__main__":
    main()
