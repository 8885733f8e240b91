"""crop_resize against a single-process OpenCV loop over the same images (target >= 1.5x on 2 cores).

    python bench/crop_resize.py [--frames 120] [--width 640] [--height 480]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import cv2

from posereg import io
from posereg.capture.layout import Capture, write_capture
from posereg.capture.room import render_room
from posereg.images import crop_resize_folder, plan_crop_resize
from posereg.settings import Crop, Image


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--frames", type=int, default=120)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    args = ap.parse_args()
    crop, image = Crop("center_square", None), Image("square", 256)
    room = render_room(frames=args.frames, width=args.width, height=args.height, trajectory="handheld", seed=0, fov_deg=70.0)
    with tempfile.TemporaryDirectory() as tmp:
        raw = Path(tmp) / "raw"
        write_capture(raw, Capture(room.images, room.centres, room.quats, {"source": "bench", "units": "m", "labels": "sfm"},
                                   K=room.K, depths_mm=room.depths_mm), 0)
        names = io.read_table(raw / "capture.csv")["image"].tolist()

        def plain(out: Path) -> None:
            plan = plan_crop_resize(args.width, args.height, crop, image)
            (out / "frames").mkdir(parents=True)
            (out / "depth").mkdir()
            for name in names:
                img = cv2.imread(str(raw / "frames" / name))
                cv2.imwrite(str(out / "frames" / name), plan.apply(img))
                depth = cv2.imread(str(raw / "depth" / name), cv2.IMREAD_UNCHANGED)
                cv2.imwrite(str(out / "depth" / name), plan.apply(depth, nearest=True))

        times = {}
        for label, fn in (("single-process OpenCV loop", plain),
                          ("posereg crop_resize", lambda out: crop_resize_folder(raw, out, crop, image))):
            best = float("inf")
            for rep in range(3):
                t = time.perf_counter()
                fn(Path(tmp) / f"{label[:5]}{rep}")
                best = min(best, time.perf_counter() - t)
            times[label] = best
            print(f"{label}: {best:.2f} s for {len(names)} frames + depth ({args.width}x{args.height} -> 256x256)")
        ratio = times["single-process OpenCV loop"] / times["posereg crop_resize"]
        print(f"ratio: {ratio:.2f}x (target >= 1.5x on 2 cores; {cv2.getNumThreads()} OpenCV threads)")


if __name__ == "__main__":
    main()
