"""The capture stage: produce ``data/raw`` from a source named in ``capture.source``.

Writes ``frames/*.png``, ``depth/*.png`` (16-bit, mm) where the source has depth,
``capture.csv`` (image, sequence, t and ground-truth or tracker pose columns), ``camera.json``
(pinhole intrinsics) and ``capture.json`` (source, seed, units, counts).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from posereg import io
from posereg.params import Section

SOURCES = ("synthetic_room",)


def run_capture(cfg: Section, seed: int, out: Path) -> dict:
    """Capture the source configured in ``cfg`` into the folder ``out``; returns capture.json."""
    source = cfg.choice("source", SOURCES)
    if source == "synthetic_room":
        from posereg.capture.room import TRAJECTORIES, render_room

        trajectory = cfg.choice("trajectory", TRAJECTORIES)
        cap = render_room(
            frames=cfg.integer("frames", min=2),
            width=cfg.integer("width", min=16),
            height=cfg.integer("height", min=16),
            trajectory=trajectory,
            seed=seed,
            fov_deg=cfg.number("fov_deg", 70.0, min=10.0, max=150.0),
        )
        info = {"source": source, "trajectory": trajectory, "units": "m", "labels": "sfm"}
        return write_capture(out, cap.images, cap.depths_mm, cap.centres, cap.quats, cap.K, seed, info)
    raise AssertionError(source)  # cfg.choice has already refused anything else


def write_capture(
    out: Path, images: list[np.ndarray], depths_mm: list[np.ndarray] | None, centres: np.ndarray,
    quats: np.ndarray, K: np.ndarray | None, seed: int, info: dict,
) -> dict:
    """Write one captured sequence in the raw layout of DESIGN.md."""
    (out / "frames").mkdir(parents=True)
    if depths_mm is not None:
        (out / "depth").mkdir()
    names = [f"{i:06d}.png" for i in range(len(images))]
    for i, name in enumerate(tqdm(names, desc="capture", leave=False)):
        io.write_image(images[i], out / "frames" / name)
        if depths_mm is not None:
            io.write_depth(depths_mm[i], out / "depth" / name)
    table = pd.DataFrame({"image": names, "sequence": 0, "t": np.arange(len(names))})
    table[io.POSITION] = centres
    table[io.QUATERNION] = quats
    io.write_table(table, out / "capture.csv")
    height, width = images[0].shape[:2]
    if K is not None:
        io.write_json(
            {"model": "PINHOLE", "width": width, "height": height,
             "fx": K[0, 0], "fy": K[1, 1], "cx": K[0, 2], "cy": K[1, 2]},
            out / "camera.json",
        )
    info = dict(info, seed=seed, frames=len(names), width=width, height=height,
                has_depth=depths_mm is not None, has_ground_truth=True)
    io.write_json(info, out / "capture.json")
    return info
