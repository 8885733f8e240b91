"""The raw layout of DESIGN.md ("Data contracts"): a :class:`Capture` and :func:`write_capture`, which writes it
as ``frames/*.png``, ``depth/*.png`` (16-bit, mm) where the source has depth, ``capture.csv`` (image,
sequence, t, pose columns, and ``split`` when the data set comes with its own), ``camera.json`` (pinhole
intrinsics, where known) and ``capture.json``. Every source module imports it from here, never from the
:mod:`posereg.capture` package, which imports them.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from tqdm import tqdm

from posereg import io


@dataclass
class Capture:
    """One captured data set, in our pose convention (DESIGN.md, Conventions)."""

    images: list[np.ndarray]  # (H, W, 3) RGB or (H, W) grayscale, uint8
    centres: np.ndarray  # (N, 3) in ``info["units"]``; NaN rows for frames without a pose
    quats: np.ndarray  # (N, 4) w x y z camera-to-world
    # at least "source", "units" (m | cm | mm) and "labels": sfm, or known (poses the capture brings, from "pose_origin")
    info: dict
    K: np.ndarray | None = None  # (3, 3) pinhole intrinsics, None where unknown (ultrasound)
    depths_mm: list[np.ndarray] | None = None
    sequences: np.ndarray | None = None  # (N,) sequence id per frame, default all 0
    names: list[str] | None = None  # frame file names, default 000000.png, ...
    split: list[str] | None = None  # "train" / "test" per frame when the data set brings a split
    extra_columns: dict[str, np.ndarray] = field(default_factory=dict)


def write_capture(out: Path, cap: Capture, seed: int) -> dict:
    """Write one capture in the raw layout of DESIGN.md; returns what capture.json holds."""
    (out / "frames").mkdir(parents=True)
    if cap.depths_mm is not None:
        (out / "depth").mkdir()
    n = len(cap.images)
    names = cap.names or [f"{i:06d}.png" for i in range(n)]
    for i, name in enumerate(tqdm(names, desc="capture", leave=False, disable=None)):
        io.write_image(cap.images[i], out / "frames" / name)
        if cap.depths_mm is not None:
            io.write_depth(cap.depths_mm[i], out / "depth" / name)
    sequences = np.zeros(n, dtype=int) if cap.sequences is None else np.asarray(cap.sequences)
    t = np.zeros(n, dtype=int)
    for s in np.unique(sequences):
        t[sequences == s] = np.arange(np.sum(sequences == s))
    table = pd.DataFrame({"image": names, "sequence": sequences, "t": t})
    table[io.POSITION] = cap.centres
    table[io.QUATERNION] = cap.quats
    if cap.split is not None:
        table["split"] = cap.split
    for key, values in cap.extra_columns.items():
        table[key] = values
    io.write_table(table, out / "capture.csv")
    height, width = cap.images[0].shape[:2]
    if cap.K is not None:
        io.write_json(
            {"model": "PINHOLE", "width": width, "height": height,
             "fx": cap.K[0, 0], "fy": cap.K[1, 1], "cx": cap.K[0, 2], "cy": cap.K[1, 2]},
            out / "camera.json",
        )
    has_pose = np.isfinite(np.asarray(cap.centres, dtype=float)).all(axis=1)
    info = dict(cap.info, seed=seed, frames=n, width=width, height=height,
                channels=1 if cap.images[0].ndim == 2 else 3, has_depth=cap.depths_mm is not None,
                has_ground_truth=bool(has_pose.any()), frames_with_pose=int(has_pose.sum()))
    io.write_json(info, out / "capture.json")
    return info
