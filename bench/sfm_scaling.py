"""SfM labelling time at N and 2N frames with sequential matching (target time(2N)/time(N) <= 2.2),
and SIFT feature budgets compared for speed at equal registration.

    python bench/sfm_scaling.py [--frames 40] [--features 1024 2048 4096]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from posereg import io
from posereg.capture.room import render_room
from posereg.settings import FeatureSettings
from posereg.sfm import run_sfm


def timed_sfm(frames: int, features: int, tmp: Path) -> tuple[float, int]:
    room = render_room(frames=frames, width=320, height=240, trajectory="handheld", seed=0, fov_deg=70.0)
    folder = tmp / f"f{frames}_{features}"
    (folder / "images").mkdir(parents=True, exist_ok=True)
    names = [f"{i:06d}.png" for i in range(frames)]
    for name, img in zip(names, room.images):
        io.write_image(img, folder / "images" / name)
    K = room.K
    camera = {"model": "PINHOLE", "width": 320, "height": 240, "fx": K[0, 0], "fy": K[1, 1], "cx": K[0, 2], "cy": K[1, 2]}
    t = time.perf_counter()
    result = run_sfm(folder / "images", names, camera, folder / "work",
                     FeatureSettings(matching="sequential", overlap=10, retrieval_k=20, max_num_features=features,
                                     max_image_size=1600, max_mapped_frames=None, seed=0))
    return time.perf_counter() - t, result.num_registered


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=40)
    ap.add_argument("--features", type=int, nargs="+", default=[1024, 2048, 4096])
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        n, n2 = args.frames, 2 * args.frames
        t1, r1 = timed_sfm(n, 4096, Path(tmp))
        t2, r2 = timed_sfm(n2, 4096, Path(tmp))
        print(f"N={n}: {t1:.1f} s ({r1}/{n} registered); 2N={n2}: {t2:.1f} s ({r2}/{n2} registered)")
        print(f"time(2N)/time(N) = {t2 / t1:.2f} (target <= 2.2)")
        for f in args.features:
            t, r = timed_sfm(n, f, Path(tmp))
            print(f"max_num_features {f}: {t:.1f} s, {r}/{n} registered")


if __name__ == "__main__":
    main()
