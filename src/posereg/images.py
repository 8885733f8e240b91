"""Crop and resize of frames and depth maps, with the pinhole intrinsics carried along.

Pixel coordinates are continuous with the image spanning ``[0, W] x [0, H]`` (COLMAP's
convention: the centre of the top-left pixel is (0.5, 0.5)), so a crop shifts the principal
point and a resize scales every intrinsic by the size ratio.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from posereg import io
from posereg.errors import PoseregError
from posereg.params import Section
from posereg.settings import Crop, Image


@dataclass(frozen=True)
class CropResize:
    """A crop box ``(x, y, w, h)`` in source pixels, then a resize to ``out_w x out_h``."""

    x: int
    y: int
    w: int
    h: int
    out_w: int
    out_h: int

    def apply(self, img: np.ndarray, nearest: bool = False) -> np.ndarray:
        crop = img[self.y : self.y + self.h, self.x : self.x + self.w]
        if (self.out_w, self.out_h) == (self.w, self.h):
            return np.ascontiguousarray(crop)
        if nearest:
            interp = cv2.INTER_NEAREST
        else:
            interp = cv2.INTER_AREA if self.out_w < self.w else cv2.INTER_LINEAR
        return cv2.resize(crop, (self.out_w, self.out_h), interpolation=interp)

    def camera(self, cam: dict) -> dict:
        sx, sy = self.out_w / self.w, self.out_h / self.h
        return dict(
            cam, width=self.out_w, height=self.out_h,
            fx=cam["fx"] * sx, fy=cam["fy"] * sy,
            cx=(cam["cx"] - self.x) * sx, cy=(cam["cy"] - self.y) * sy,
        )


def plan_crop_resize(width: int, height: int, crop: Crop, image: Image, auto_box: list | None = None) -> CropResize:
    """The crop box and output size that the ``crop`` and ``image`` params ask for on a W x H frame.

    ``auto`` takes ``auto_box``, the image region the capture names (``crop_box`` in
    capture.json: the ultrasound image inside its machine screen), and crops nothing without one.
    """
    x, y, w, h = crop_box(width, height, crop, auto_box)
    if image.resize == "none":
        out_w, out_h = w, h
    elif image.resize == "square":
        out_w = out_h = image.size
    elif w <= h:
        out_w, out_h = image.size, max(1, round(h * image.size / w))
    else:
        out_w, out_h = max(1, round(w * image.size / h)), image.size
    return CropResize(x, y, w, h, out_w, out_h)


def plan_capped(width: int, height: int, crop: Crop, max_size: int, auto_box: list | None = None) -> CropResize:
    """The same crop box as :func:`plan_crop_resize`, kept at its own resolution unless its longer side
    exceeds ``max_size`` (then scaled down to it, aspect kept): the frames SfM and localisation read."""
    x, y, w, h = crop_box(width, height, crop, auto_box)
    scale = min(1.0, max_size / max(w, h))
    return CropResize(x, y, w, h, max(1, round(w * scale)), max(1, round(h * scale)))


def crop_box(width: int, height: int, crop: Crop, auto_box: list | None) -> tuple[int, int, int, int]:
    """``(x, y, w, h)``: the crop the ``crop`` params ask for on a W x H frame."""
    mode, given = crop.mode, crop.view()  # ``given``: where the box comes from, named in its errors
    if mode == "auto":
        if auto_box is None:
            mode = "none"
        else:
            given = Section({"mode": "box", "box": list(auto_box)}, "capture.json crop_box")
            mode = "box"
    if mode == "none":
        x, y, w, h = 0, 0, width, height
    elif mode == "center_square":
        w = h = min(width, height)
        x, y = (width - w) // 2, (height - h) // 2
    else:
        box = given.get("box")
        if (not isinstance(box, list) or len(box) != 4
                or not all(isinstance(v, int) and not isinstance(v, bool) for v in box)):
            raise given.fail("box", box, "[x, y, width, height] in integer pixels")
        x, y, w, h = box
        if x < 0 or y < 0 or w < 1 or h < 1 or x + w > width or y + h > height:
            raise given.fail("box", box, f"a box inside the {width}x{height} image")
    return x, y, w, h


def crop_resize_folder(raw: Path, out: Path, crop: Crop, image: Image, sfm_out: Path | None = None,
                       sfm_max_size: int | None = None, workers: int | None = None) -> dict:
    """Crop and resize every frame (and depth map) listed in ``raw/capture.csv`` into ``out``; with
    ``sfm_out``, also the same crops at their own resolution, capped at ``sfm_max_size`` on the longer side
    (:func:`plan_capped`), for SfM and localisation, each raw frame read once for both.

    Frames are independent, and OpenCV's decode, resize and encode release the GIL, so a thread
    per core does them in parallel (``workers``, default the number of cores).
    """
    table = io.read_table(raw / "capture.csv")
    names = table["image"].tolist()
    if not names:
        raise PoseregError(f"{raw / 'capture.csv'}: lists no frames")
    has_depth = (raw / "depth").is_dir()
    first = io.read_image(io.resolve_inside(raw / "frames", names[0]), cv2.IMREAD_UNCHANGED, rgb=False)
    capture = raw / "capture.json"
    auto_box = io.read_json(capture).get("crop_box") if capture.exists() else None
    plans = {out: plan_crop_resize(first.shape[1], first.shape[0], crop, image, auto_box)}
    if sfm_out is not None:
        plans[sfm_out] = plan_capped(first.shape[1], first.shape[0], crop, sfm_max_size, auto_box)
    for folder in plans:
        (folder / "frames").mkdir(parents=True)
    if has_depth:  # depth is for the networks (SpaceYNet's depth head); SfM reads none
        (out / "depth").mkdir()

    def one(name: str) -> None:
        # Pixels go through untouched in channel order (BGR on disk stays BGR): no conversion needed.
        img = io.read_image(io.resolve_inside(raw / "frames", name), cv2.IMREAD_UNCHANGED, rgb=False)
        if img.shape[:2] != first.shape[:2]:
            raise PoseregError(
                f"{raw / 'frames' / name}: image is {img.shape[1]}x{img.shape[0]}, but "
                f"{names[0]} is {first.shape[1]}x{first.shape[0]}; expected frames of one size"
            )
        for folder, plan in plans.items():
            io.write_image(plan.apply(img), folder / "frames" / name, rgb=False)
        if has_depth:
            depth = io.read_depth(io.resolve_inside(raw / "depth", name))
            if depth.shape != img.shape[:2]:
                raise PoseregError(f"{raw / 'depth' / name}: depth map size {depth.shape} differs from its frame's")
            io.write_depth(plans[out].apply(depth, nearest=True), out / "depth" / name)

    with ThreadPoolExecutor(max_workers=workers or os.cpu_count() or 1) as pool:
        # list() re-raises the first failing frame's error, in frame order
        list(tqdm(pool.map(one, names), total=len(names), desc="crop_resize", leave=False, disable=None))
    for folder, plan in plans.items():
        _write_cameras(raw, table.copy(), plan, folder)
    main = plans[out]
    info = {"crop_box": [main.x, main.y, main.w, main.h], "size": [main.out_w, main.out_h]}
    if sfm_out is not None:
        info["sfm_size"] = [plans[sfm_out].out_w, plans[sfm_out].out_h]
    return info


def _write_cameras(raw: Path, table, plan: CropResize, out: Path) -> None:
    """frames.csv and camera.json in ``out``, the intrinsics (camera.json's, per-frame ones) carried through ``plan``."""
    if {"fx", "fy", "cx", "cy"} <= set(table.columns):  # per-frame intrinsics travel like camera.json's
        cams = [plan.camera(dict(zip(("fx", "fy", "cx", "cy"), row))) for row in table[["fx", "fy", "cx", "cy"]].to_numpy()]
        for key in ("fx", "fy", "cx", "cy"):
            table[key] = [c[key] for c in cams]
    io.write_table(table, out / "frames.csv")
    if (raw / "camera.json").exists():
        io.write_json(plan.camera(io.read_camera(raw / "camera.json")), out / "camera.json")
