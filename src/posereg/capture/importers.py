"""Importers for data people already have: each format is converted once into our convention.

Our pose (DESIGN.md, Conventions): the camera (probe) centre in the world (reference) frame and
the unit quaternion ``qw qx qy qz`` rotating camera-frame vectors into the world frame, ``qw >= 0``,
camera axes x right, y down, z forward (OpenCV / COLMAP). Pixel centres are at ``(0.5, 0.5)``
(COLMAP), so the principal point of an undistorted ``W x H`` image is near ``(W/2, H/2)``.

=============  ==========================================================================
format         what is read, and the conversion (``R_cw`` world-to-camera, ``C`` centre)
=============  ==========================================================================
plus           PLUS ``.igs.mha`` file or a folder of them (one sequence each): probe pose in
               the patient reference, ``T = inv(ReferenceToTracker) @ ProbeToTracker``, mm.
               The rotation of ``T`` is orthonormalised (SVD, ``U Vᵀ``): a probe transform
               that carries scale keeps only its rigid part (image-to-probe calibration is
               separate). Frames whose probe or reference transform is not OK, or whose
               ImageStatus is not OK, are dropped and counted. Grayscale, no intrinsics.
cambridge      Cambridge Landmarks ``dataset_{train,test}.txt``: ``image X Y Z W P Q R`` with
               ``C = (X, Y, Z)`` and ``(W, P, Q, R)`` the world-to-camera rotation (VisualSfM
               NVM convention), so ``q = quat(R(W, P, Q, R)ᵀ)``. Metres.
7scenes        ``seq-XX/frame-NNNNNN.color.png`` with ``.pose.txt`` (4x4 camera-to-world,
               metres, OpenCV axes): ``C = T[:3, 3]``, ``q = quat(T[:3, :3])``;
               ``frame-*.depth.png`` (mm, 65535 = none → 0) when every frame has one.
tum            TUM RGB-D ``rgb.txt`` + ``groundtruth.txt`` (``t tx ty tz qx qy qz qw``,
               camera-to-world, metres); each image takes the ground truth nearest in time,
               one-to-one and within ``max_difference`` (0.02 s), as TUM's associate.py does.
middlebury     ``*_par.txt`` ``name K R t`` with ``x ~ K [R | t]``: ``C = -Rᵀ t``,
               ``q = quat(Rᵀ)``. Images stored turned by 90° against their calibration are
               detected and the calibration is turned to match (see :func:`_read_middlebury`);
               the turn applied per view is the ``turn`` column (90 ccw, -90 cw, 0).
colmap         a model folder (.bin or .txt, pycolmap): ``cam_from_world`` → our pose by
               :func:`geometry.pose_from_world_to_camera`; per-image K of its camera (any
               distortion is dropped, with a warning). Images from ``options.images``, else
               the first ``images/`` folder in, above or two above the model (``sparse/0``).
nerf           ``transforms.json`` or ``transforms_{train,val,test}.json``: ``transform_matrix``
               is camera-to-world in OpenGL axes (x right, y up, z back), so
               ``R = M[:3, :3] @ diag(1, -1, -1)``, ``C = M[:3, 3]``;
               ``fx = W / 2 / tan(camera_angle_x / 2)`` (``fl_x``, ``cx``… where given). With
               keep_split its val views are labelled train (our split has train and test).
csv            ``image tx ty tz qw qx qy qz`` already in our convention; ``units`` required;
               optional ``sequence`` and ``split`` columns; images relative to the CSV's folder
               (or ``options.images``).
images         a folder of images, no poses (labels "sfm").
video          every ``every``-th frame of a video file, no poses (labels "sfm").
=============  ==========================================================================

Units: a format whose files carry a unit (plus: mm; cambridge, 7scenes, tum, middlebury: m) is
converted to ``units`` (default: that unit); elsewhere (colmap, nerf: arbitrary SfM scale; csv,
images, video) ``units`` names the unit of the numbers as they are (default m; csv requires it).

Intrinsics, where the format has none of its own: ``options`` ``fx fy cx cy`` (all four), else a
``camera.json`` (io.read_camera) beside the data, else the format's published default: 7-Scenes
585, 585, 320, 240; TUM the ROS default 525, 525 at the centre; Cambridge 744.375 px at 480 rows
(DSAC++'s default.config for 852x480 frames) scaled to the image height, centred; images and video a
horizontal field of view of ``options.fov_deg`` (default 60°), centred; csv none. Where views have their own K (middlebury,
colmap), ``Capture.K`` is the most common one and, when they differ, ``extra_columns`` holds
``fx fy cx cy`` per frame.

``every`` keeps frames 0, every, 2·every, … of each sequence after frames without a pose are
dropped (for video: of the video's frame index). ``names`` are flat: the path relative to the
data folder with ``/`` → ``_`` and the suffix ``.png`` (``seq1/frame00001.png`` →
``seq1_frame00001.png``; 7-Scenes also drops ``.color``: ``seq-01_frame-000000.png``; PLUS
``<file stem>_NNNN.png``; video ``frame_NNNNNN.png``).
"""

from __future__ import annotations

import logging
import math
from collections import Counter
from dataclasses import dataclass, field
from difflib import get_close_matches
from pathlib import Path, PurePosixPath
from typing import Any, Callable

import cv2
import numpy as np
import pandas as pd
from tqdm import tqdm

from posereg import io
from posereg.capture.layout import Capture
from posereg.errors import PoseregError
from posereg.geometry import normalize_quat, pose_from_world_to_camera, quat_to_rotmat, rotmat_to_quat
from posereg.registry import Registry

log = logging.getLogger(__name__)

UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}  # metres per unit
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
DEFAULT_FOV_DEG = 60.0

_INTRINSICS = ("fx", "fy", "cx", "cy")


@dataclass
class _Frame:
    name: str  # flat PNG name
    image: Path | np.ndarray
    where: str  # "file: row N", for messages
    centre: np.ndarray | None = None  # (3,) in the source's units
    quat: np.ndarray | None = None  # (4,) w x y z camera-to-world
    sequence: str = ""
    split: str | None = None
    K: np.ndarray | None = None
    depth: Path | None = None
    extra: dict[str, float] = field(default_factory=dict)


@dataclass
class _Source:
    frames: list[_Frame]
    native_units: str | None  # None: the numbers carry no unit; ``units`` names it
    counts: dict[str, Any] = field(default_factory=dict)
    K: np.ndarray | None = None  # shared intrinsics where frames carry none
    camera: dict | None = None  # camera.json the intrinsics came from (its size is checked)
    default_K: Callable[[int, int], np.ndarray] | None = None  # from the image size, when K is None
    has_split: bool = False
    subsampled: bool = False  # ``every`` already applied by the reader (video)
    depth_invalid: int | None = None  # raw depth value meaning "no depth", written as 0
    source: str = "folder"


def _positive(value: Any) -> bool:
    return not isinstance(value, bool) and isinstance(value, (int, float)) and math.isfinite(value) and value > 0


@dataclass(frozen=True)
class OptionRule:
    """One import option (``capture.folder.options.<key>``): its default, what it must be, and the test."""

    default: Any
    expected: str
    valid: Callable[[Any], bool]


_PIXELS = OptionRule(None, "a positive number (pixels)", _positive)
_NAME = "a non-empty string"
# Every option any format reads, each with its default and bound, written once: a format's registry entry
# lists the keys it reads (@_register), and _Options checks each given value here before anything is read.
OPTION_RULES: dict[str, OptionRule] = {
    **{key: _PIXELS for key in _INTRINSICS},
    "fov_deg": OptionRule(DEFAULT_FOV_DEG, "a horizontal field of view in (0, 180) degrees",
                          lambda v: _positive(v) and v < 180.0),
    "max_difference": OptionRule(0.02, "a positive number (seconds between an image and its pose)", _positive),
    "depth": OptionRule(True, "true or false", lambda v: isinstance(v, bool)),
    "turn": OptionRule("auto", "one of ['auto', 'none', 'ccw', 'cw']", lambda v: v in ("auto", "none", "ccw", "cw")),
    "images": OptionRule(None, "a folder (a non-empty string)", lambda v: isinstance(v, str) and v != ""),
    "probe_transform": OptionRule("ProbeToTracker", _NAME, lambda v: isinstance(v, str) and v != ""),
    "reference_transform": OptionRule("ReferenceToTracker", f"{_NAME}, or null for poses in the tracker's frame",
                                      lambda v: v is None or isinstance(v, str)),
}


def check_options(options: dict | None, fmt: str) -> None:
    """Refuse, in one line naming ``capture.folder.options``, a key format ``fmt`` does not read, a value its
    rule (:data:`OPTION_RULES`) refuses, or intrinsics given in part: before anything is captured."""
    _Options(options, fmt)


class _Options:
    """``options`` of one format, checked whole on creation: unknown keys refused with the nearest name, each
    given value against its rule, the intrinsics all or none; :meth:`get` then returns a value or its default."""

    def __init__(self, options: dict | None, fmt: str):
        self.data = dict(options or {})
        self.fmt = fmt
        known = IMPORTERS.entry(fmt).options
        unknown = sorted(set(self.data) - set(known))
        if unknown:
            near = get_close_matches(str(unknown[0]), known, n=1, cutoff=0.6)
            hint = f"did you mean '{near[0]}'?" if near else f"allowed: {', '.join(known) or 'none'}"
            raise PoseregError(f"capture.folder.options: unknown key(s) {unknown} for format {fmt!r}; {hint}")
        for key, value in self.data.items():
            rule = OPTION_RULES[key]
            if not rule.valid(value):
                raise PoseregError(f"capture.folder.options.{key}: expected {rule.expected}, got {value!r}")
        given = [k for k in _INTRINSICS if k in self.data]
        if given and len(given) < len(_INTRINSICS):
            raise PoseregError(f"capture.folder.options: intrinsics need all of fx, fy, cx, cy; missing "
                               f"{[k for k in _INTRINSICS if k not in given]}")

    def get(self, key: str) -> Any:
        return self.data.get(key, OPTION_RULES[key].default)

    def intrinsics(self) -> np.ndarray | None:
        if not any(k in self.data for k in _INTRINSICS):
            return None
        return _K(*(float(self.data[k]) for k in _INTRINSICS))


_Reader = Callable[[Path, _Options, int], _Source]


# The one registry of import formats, filled by @_register on each reader, in FORMATS order: each entry's
# object is the reader, ``reader(path, options, every) -> _Source``, with its ``options`` (the keys it reads;
# anything else is refused, so typos do not pass silently) and ``poses``, where the data set's poses come
# from (capture.json's ``pose_origin``, in the report's Labels section), None for a format without poses.
IMPORTERS = Registry("import format")


def _register(name: str, options: tuple[str, ...] = (), *, poses: str | None) -> Callable[[_Reader], _Reader]:
    """Register the decorated reader as format ``name``, reading ``options``, its poses from ``poses``."""
    return IMPORTERS.register(name, options=tuple(options), poses=poses)


def import_dataset(
    path: Path,
    fmt: str,
    *,
    units: str | None,
    every: int,
    keep_split: bool,
    options: dict | None,
) -> Capture:
    """Read the data set at ``path`` in format ``fmt`` (one of FORMATS) into a :class:`Capture`."""
    importer = IMPORTERS.entry(fmt, "format")
    if units is not None and units not in UNITS:
        raise PoseregError(f"units {units!r} is unknown; expected one of {', '.join(UNITS)}")
    if fmt == "csv" and units is None:
        raise PoseregError(f"{path}: the csv format needs units (m, cm or mm) for its tx ty tz")
    if isinstance(every, bool) or not isinstance(every, int) or every < 1:
        raise PoseregError(f"every: expected an integer >= 1, got {every!r}")
    path = Path(path)
    if not path.exists():
        raise PoseregError(f"{path}: not found")
    opts = _Options(options, fmt)
    src = importer.obj(path, opts, every)
    return _assemble(src, fmt, units, every, keep_split, path)


# --------------------------------------------------------------------------------- assembly


def _assemble(src: _Source, fmt: str, units: str | None, every: int, keep_split: bool, path: Path) -> Capture:
    frames = src.frames if src.subsampled else _every(src.frames, every)
    if not frames:
        raise PoseregError(f"{path}: no frames to import as {fmt}; expected at least one frame with a pose "
                           f"(counts: {src.counts})")
    seen: dict[str, str] = {}
    for f in frames:
        if f.name in seen:
            raise PoseregError(f"{f.where}: duplicate image name {f.name!r} (also {seen[f.name]})")
        seen[f.name] = f.where

    images = [f.image if isinstance(f.image, np.ndarray) else io.read_image(f.image)
              for f in tqdm(frames, desc=f"import {fmt}", leave=False, disable=None)]
    shape = images[0].shape
    for f, img in zip(frames, images):
        if img.shape != shape:
            raise PoseregError(f"{f.where}: image is {img.shape[1]}x{img.shape[0]} but the first is "
                               f"{shape[1]}x{shape[0]}; every frame must have one size")
    height, width = shape[:2]

    out_units = units or src.native_units or "m"
    scale = UNITS[src.native_units] / UNITS[out_units] if src.native_units else 1.0
    centres = np.array([np.full(3, np.nan) if f.centre is None else f.centre * scale for f in frames])
    quats = np.array([np.full(4, np.nan) if f.quat is None else f.quat for f in frames])

    extra: dict[str, np.ndarray] = {}
    K = src.K
    per_frame = [f.K for f in frames if f.K is not None]
    if per_frame:
        counts = Counter(tuple(np.round(k, 9).ravel()) for k in per_frame)
        K = np.array(counts.most_common(1)[0][0]).reshape(3, 3)
        if len(counts) > 1:
            extra.update(fx=np.array([k[0, 0] for k in per_frame]), fy=np.array([k[1, 1] for k in per_frame]),
                         cx=np.array([k[0, 2] for k in per_frame]), cy=np.array([k[1, 2] for k in per_frame]))
    if K is None and src.default_K is not None:
        K = src.default_K(width, height)
    if src.camera is not None and (src.camera["width"], src.camera["height"]) != (width, height):
        raise PoseregError(f"{src.camera['path']}: is for {src.camera['width']}x{src.camera['height']} images; "
                           f"these are {width}x{height}")
    for key in frames[0].extra:
        extra[key] = np.array([f.extra[key] for f in frames])

    depths = None
    if frames[0].depth is not None and all(f.depth is not None for f in frames):
        depths = [_read_depth(f.depth, src.depth_invalid, (height, width)) for f in frames]

    sequence_ids = {name: i for i, name in enumerate(dict.fromkeys(f.sequence for f in frames))}
    sequences = np.array([sequence_ids[f.sequence] for f in frames])
    sequence_names = list(sequence_ids)
    split = [f.split for f in frames] if keep_split and src.has_split else None
    if keep_split and split is None:
        log.warning("%s: keep_split, but this data set brings no split of its own", fmt)
    has_pose = any(f.centre is not None for f in frames)
    info = {"source": src.source, "format": fmt, "units": out_units,
            "labels": "known" if has_pose else "sfm", "imported": len(frames), **src.counts}
    if has_pose:
        info["pose_origin"] = IMPORTERS.entry(fmt).poses
    if sequence_names != [""]:
        info["sequence_names"] = sequence_names
    if split is not None:
        info["split_counts"] = dict(Counter(split))
    log.info("imported %d frames (%s): %s", len(frames), fmt, src.counts)
    return Capture(images, centres, quats, info, K=K, depths_mm=depths, sequences=sequences,
                   names=[f.name for f in frames], split=split, extra_columns=extra)


def _every(frames: list[_Frame], every: int) -> list[_Frame]:
    if every == 1:
        return frames
    position: Counter = Counter()
    kept = []
    for f in frames:
        if position[f.sequence] % every == 0:
            kept.append(f)
        position[f.sequence] += 1
    return kept


def _read_depth(path: Path, invalid: int | None, shape: tuple[int, int]) -> np.ndarray:
    depth = io.read_depth(path)
    if invalid is not None:
        depth[depth == invalid] = 0.0
    if depth.shape != shape:
        raise PoseregError(f"{path}: depth map is {depth.shape[1]}x{depth.shape[0]}; "
                           f"the colour image is {shape[1]}x{shape[0]}")
    return depth


# ---------------------------------------------------------------------------- shared helpers


def _K(fx: float, fy: float, cx: float, cy: float) -> np.ndarray:
    return np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]])


def _fov_K(width: int, height: int, fov_deg: float) -> np.ndarray:
    f = width / 2 / math.tan(math.radians(fov_deg) / 2)
    return _K(f, f, width / 2, height / 2)


def _intrinsics(src: _Source, opts: _Options, folder: Path, default: Callable[[int, int], np.ndarray] | None) -> str:
    """Fill ``src`` with options' K, else camera.json's in ``folder``, else ``default``; says which."""
    K = opts.intrinsics()
    if K is not None:
        src.K = K
        return "options"
    if (folder / "camera.json").is_file():
        src.camera = dict(io.read_camera(folder / "camera.json"), path=str(folder / "camera.json"))
        src.K = io.camera_matrix(src.camera)
        return "camera.json"
    src.default_K = default
    return "default" if default is not None else "none"


def _flat_name(rel: str) -> str:
    parts = [p for p in PurePosixPath(rel.replace("\\", "/")).parts if p not in ("", ".")]
    return "_".join(parts[:-1] + [PurePosixPath(parts[-1]).stem]) + ".png"


def _image(root: Path, name: str, where: str) -> Path:
    """The image ``name`` listed at ``where``, inside ``root`` and present."""
    try:
        path = io.resolve_inside(root, name)
    except PoseregError as exc:
        raise PoseregError(f"{where}: {exc}") from None
    if not path.is_file():
        raise PoseregError(f"{where}: image {name!r} not found (looked for {path})")
    return path


def _numbers(tokens: list[str], n: int, where: str, expected: str) -> np.ndarray:
    try:
        values = np.array(tokens, dtype=np.float64)
    except ValueError:
        raise PoseregError(f"{where}: expected {expected}, got {' '.join(tokens)!r}") from None
    if values.size != n:
        raise PoseregError(f"{where}: expected {expected} ({n} numbers), got {values.size}")
    if not np.isfinite(values).all():
        raise PoseregError(f"{where}: non-finite value in {' '.join(tokens)!r}; expected {expected}")
    return values


def _unit_quat(q: np.ndarray, where: str) -> np.ndarray:
    norm = np.linalg.norm(q)
    if not norm > 1e-6:
        raise PoseregError(f"{where}: zero quaternion {q.tolist()}; expected a rotation")
    return q / norm


def _rotation(R: np.ndarray, where: str, scale: list[float] | None = None) -> np.ndarray:
    """Our quaternion of a camera-to-world matrix, orthonormalised by SVD (the nearest rotation)."""
    U, S, Vt = np.linalg.svd(R)
    if np.linalg.det(U @ Vt) < 0 or S.min() < 1e-9:
        raise PoseregError(f"{where}: rotation part {R.round(6).tolist()} is not a rotation (reflection or singular)")
    if scale is not None:
        scale.append(float(np.abs(S - 1.0).max()))
    return rotmat_to_quat(U @ Vt)


def _text_rows(path: Path) -> list[tuple[int, list[str]]]:
    """``(line number, tokens)`` of the non-empty, non-``#`` lines of a text file."""
    if not path.is_file():
        raise PoseregError(f"{path}: file not found")
    try:
        lines = path.read_text().splitlines()
    except UnicodeDecodeError:
        raise PoseregError(f"{path}: not a text file") from None
    return [(i + 1, line.split()) for i, line in enumerate(lines) if line.strip() and not line.lstrip().startswith("#")]


def _image_size(path: Path) -> tuple[int, int]:
    img = io.read_image(path, cv2.IMREAD_UNCHANGED)
    return img.shape[1], img.shape[0]


# ------------------------------------------------------------------------------------ plus


def _plus_stem(name: str) -> str:
    """``…_fCal2.0.igs.mha`` -> ``…_fCal2.0``: only the sequence-file suffixes come off, not every dot."""
    for suffix in (".igs.mha", ".igs.mhd", ".seq.mha", ".mha", ".mhd"):
        if name.lower().endswith(suffix):
            return name[: -len(suffix)]
    return Path(name).stem


@_register("plus", ("probe_transform", "reference_transform"), poses="the tracker of the PLUS sequence")
def _read_plus(path: Path, opts: _Options, every: int) -> _Source:
    from posereg.capture.plus import read_plus_sequence

    probe = opts.get("probe_transform").removesuffix("Transform")
    reference = opts.get("reference_transform")
    reference = reference.removesuffix("Transform") if reference else None
    files = sorted(p for p in path.iterdir() if p.name.endswith(".mha") or p.name.endswith(".mhd")) \
        if path.is_dir() else [path]
    if not files:
        raise PoseregError(f"{path}: no .mha / .mhd sequence files in this folder")
    frames, total, dropped, dropped_image, scale = [], 0, 0, 0, []
    spacing = None
    for file in files:
        seq = read_plus_sequence(file)
        total += len(seq.frame_ids)
        spacing = spacing or seq.header.get("ElementSpacing")
        T, valid = seq.transform(probe)
        if reference is not None:
            ref, ref_valid = seq.transform(reference)
            valid &= ref_valid
            ok = valid[:, None, None]
            T = np.where(ok, np.linalg.inv(np.where(ok, ref, np.eye(4))) @ T, np.nan)  # ProbeToReference
        image_ok = seq.image_ok()
        dropped += int((~valid & image_ok).sum())
        dropped_image += int((~image_ok).sum())
        stem = _plus_stem(file.name)
        times = seq.timestamps()
        for i, frame_id in enumerate(seq.frame_ids):
            if not (valid[i] and image_ok[i]):
                continue
            where = f"{file}: frame {frame_id}"
            frames.append(_Frame(
                name=f"{stem}_{frame_id:04d}.png", image=seq.images[i], where=where,
                centre=T[i, :3, 3], quat=_rotation(T[i, :3, :3], where, scale),
                sequence=stem, extra={"timestamp": times[i]},
            ))
    counts = {"frames_listed": total, "dropped_invalid": dropped,
              "dropped_invalid_image": dropped_image, "pose": f"inv({reference})·{probe}" if reference else probe,
              "rotation_orthonormalised": "svd", "max_scale_deviation": max(scale, default=0.0),
              "element_spacing": spacing}
    return _Source(frames, "mm", counts)


# ------------------------------------------------------------------------------- cambridge


def _cambridge_header_lines(lines: list[str]) -> int:
    """How many of the file's first three lines are its header (``Visual Landmark Dataset V1``, the column
    line, a blank): the dataset's own files have all three, files others wrote may have none."""
    for n, line in enumerate(lines[:3]):
        tokens = line.split()
        if len(tokens) == 8 and all(_is_number(t) for t in tokens[1:]):
            return n
    return min(3, len(lines))


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


@_register("cambridge", _INTRINSICS, poses="the data set's own SfM reconstruction")
def _read_cambridge(path: Path, opts: _Options, every: int) -> _Source:
    if path.is_file():
        lists, root = [(path, "test" if "test" in path.name else "train")], path.parent
    else:
        root = path
        lists = [(path / f"dataset_{s}.txt", s) for s in ("train", "test") if (path / f"dataset_{s}.txt").is_file()]
        if not lists:
            raise PoseregError(f"{path}: no dataset_train.txt or dataset_test.txt (Cambridge Landmarks)")
    frames = []
    for file, split in lists:
        if not file.is_file():
            raise PoseregError(f"{file}: file not found")
        lines = file.read_text().splitlines()
        skip = _cambridge_header_lines(lines)
        for n, line in enumerate(lines[skip:], start=skip + 1):
            tokens = line.split()
            if not tokens:
                continue
            where = f"{file}: row {n}"
            if len(tokens) != 8:
                raise PoseregError(f"{where}: expected 'image X Y Z W P Q R', got {line.strip()!r}")
            v = _numbers(tokens[1:], 7, where, "X Y Z W P Q R")
            R_cw = quat_to_rotmat(_unit_quat(v[3:], where))
            frames.append(_Frame(
                name=_flat_name(tokens[0]), image=_image(root, tokens[0], where), where=where,
                centre=v[:3], quat=rotmat_to_quat(R_cw.T),
                sequence=PurePosixPath(tokens[0]).parts[0] if "/" in tokens[0] else "", split=split,
            ))
    src = _Source(frames, "m", has_split=True)
    src.counts = {"frames_listed": len(frames), "intrinsics": _intrinsics(
        src, opts, root, lambda w, h: _K(744.375 * h / 480, 744.375 * h / 480, w / 2, h / 2))}
    return src


# --------------------------------------------------------------------------------- 7scenes


@_register("7scenes", _INTRINSICS + ("depth",), poses="KinectFusion tracking of the RGB-D sequence")
def _read_7scenes(path: Path, opts: _Options, every: int) -> _Source:
    seqs = sorted(p for p in path.iterdir() if p.is_dir() and p.name.startswith("seq-")) if path.is_dir() else []
    if not seqs:
        raise PoseregError(f"{path}: no seq-XX folders (7-Scenes scene folder expected)")
    split_of: dict[str, str] = {}
    for file, split in (("TrainSplit.txt", "train"), ("TestSplit.txt", "test")):
        if (path / file).is_file():
            for n, tokens in _text_rows(path / file):
                name = tokens[0].lower()
                if not name.startswith("sequence") or not name[8:].isdigit():
                    raise PoseregError(f"{path / file}: row {n}: expected 'sequenceN', got {tokens[0]!r}")
                split_of[f"seq-{int(name[8:]):02d}"] = split
    want_depth = opts.get("depth")
    frames = []
    for seq in seqs:
        if split_of and seq.name not in split_of:
            raise PoseregError(f"{seq}: sequence in neither TrainSplit.txt nor TestSplit.txt")
        colour = sorted(seq.glob("frame-*.color.png"))
        if not colour:
            raise PoseregError(f"{seq}: no frame-NNNNNN.color.png images")
        for img in colour:
            stem = img.name.removesuffix(".color.png")
            pose_file = seq / f"{stem}.pose.txt"
            where = f"{pose_file}"
            rows = _text_rows(pose_file)
            T = _numbers([t for _, r in rows for t in r], 16, where, "a 4x4 camera-to-world matrix").reshape(4, 4)
            depth = seq / f"{stem}.depth.png"
            frames.append(_Frame(
                name=f"{seq.name}_{stem}.png", image=img, where=where, centre=T[:3, 3],
                quat=_rotation(T[:3, :3], where), sequence=seq.name, split=split_of.get(seq.name),
                depth=depth if want_depth and depth.is_file() else None,
            ))
    src = _Source(frames, "m", has_split=bool(split_of), depth_invalid=65535)
    src.counts = {"frames_listed": len(frames), "intrinsics": _intrinsics(
        src, opts, path, lambda w, h: _K(585.0, 585.0, 320.0, 240.0))}
    if want_depth and any(f.depth is None for f in frames) and any(f.depth is not None for f in frames):
        log.warning("%s: some frames have no depth map; importing no depth", path)
    return src


# ------------------------------------------------------------------------------------- tum


def associate(first: np.ndarray, second: np.ndarray, max_difference: float) -> list[tuple[int, int]]:
    """Index pairs matching timestamps one-to-one, closest first, within ``max_difference``.

    TUM's associate.py: every pair closer than ``max_difference`` is a candidate; candidates are
    taken in order of increasing difference, each timestamp at most once.
    """
    order = np.argsort(second)
    s = second[order]
    candidates = []
    for i, t in enumerate(first):
        lo, hi = np.searchsorted(s, t - max_difference, "left"), np.searchsorted(s, t + max_difference, "right")
        candidates += [(abs(t - s[j]), i, int(order[j])) for j in range(lo, hi) if abs(t - s[j]) < max_difference]
    used_a, used_b, pairs = set(), set(), []
    for _, a, b in sorted(candidates):
        if a not in used_a and b not in used_b:
            used_a.add(a), used_b.add(b), pairs.append((a, b))
    return sorted(pairs)


@_register("tum", _INTRINSICS + ("max_difference",), poses="the motion-capture ground truth")
def _read_tum(path: Path, opts: _Options, every: int) -> _Source:
    max_difference = float(opts.get("max_difference"))
    rgb_file, gt_file = path / "rgb.txt", path / "groundtruth.txt"
    rgb = _text_rows(rgb_file)
    gt = _text_rows(gt_file)
    for n, tokens in rgb:
        if len(tokens) != 2:
            raise PoseregError(f"{rgb_file}: row {n}: expected 'timestamp filename', got {' '.join(tokens)!r}")
    rgb_t = np.array([_numbers(t[:1], 1, f"{rgb_file}: row {n}", "a timestamp")[0] for n, t in rgb])
    gt_v = np.array([_numbers(t, 8, f"{gt_file}: row {n}", "timestamp tx ty tz qx qy qz qw")
                     for n, t in gt]).reshape(-1, 8)
    pairs = associate(rgb_t, gt_v[:, 0], max_difference)
    frames = []
    for a, b in pairs:
        n, tokens = rgb[a]
        where = f"{rgb_file}: row {n}"
        q = gt_v[b, [7, 4, 5, 6]]  # qx qy qz qw -> w x y z
        _unit_quat(q, f"{gt_file}: row {gt[b][0]}")
        frames.append(_Frame(
            name=_flat_name(tokens[1]), image=_image(path, tokens[1], where), where=where,
            centre=gt_v[b, 1:4], quat=rotmat_to_quat(quat_to_rotmat(q)),
            extra={"timestamp": rgb_t[a], "timestamp_groundtruth": gt_v[b, 0]},
        ))
    src = _Source(frames, "m")
    src.counts = {"frames_listed": len(rgb), "dropped_no_match": len(rgb) - len(pairs),
                  "max_difference_s": max_difference, "intrinsics": _intrinsics(
                      src, opts, path, lambda w, h: _K(525.0, 525.0, w / 2, h / 2))}
    return src


# ------------------------------------------------------------------------------ middlebury

# Turning the stored image by 90° against its calibration (a W x H calibrated frame stored as
# H x W). ccw: x' = v, y' = W - u; cw: x' = H - v, y' = u. Camera axes turn with it, x_cam' = Q x_cam.
_TURNS = {
    "ccw": np.array([[0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
    "cw": np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]),
}


def _needs_turn(K: np.ndarray, width: int, height: int) -> bool:
    """Whether the principal point fits the image turned by 90° better than as stored."""
    cx, cy = K[0, 2], K[1, 2]
    as_stored = abs(cx / width - 0.5) + abs(cy / height - 0.5)
    turned = abs(cx / height - 0.5) + abs(cy / width - 0.5)
    return width != height and turned < as_stored


def _turn_middlebury(K: np.ndarray, R: np.ndarray, t: np.ndarray, turn: str, width: int, height: int):
    """``(K', R', t')`` of a view whose stored ``width x height`` image is its calibrated frame turned.

    The calibrated frame is ``height x width``. ccw: ``K' = (fy, fx, cy, height - cx)``; cw:
    ``K' = (fy, fx, width - cy, cx)``; ``R' = Q R``, ``t' = Q t`` with ``Q`` of :data:`_TURNS`.
    """
    fx, fy, cx, cy = K[0, 0], K[1, 1], K[0, 2], K[1, 2]
    K2 = _K(fy, fx, cy, height - cx) if turn == "ccw" else _K(fy, fx, width - cy, cx)
    Q = _TURNS[turn]
    return K2, Q @ R, Q @ t


@_register("middlebury", ("turn",), poses="the calibration of the multi-view set")
def _read_middlebury(path: Path, opts: _Options, every: int) -> _Source:
    """Middlebury multi-view ``*_par.txt``.

    Images stored turned by 90° against their calibration (the shared templeRing copy: PNGs
    480x640, principal point of a 640x480 frame) are recognised by the principal point
    (:func:`_needs_turn`); the calibration is turned to match the stored image. The direction
    comes from ``options.turn`` (ccw | cw | none), else from the view's latitude in
    ``*_ang.txt``: negative ⇒ ccw, positive ⇒ cw (the Stanford gantry's two configurations,
    checked on templeRing against the object's silhouette); without either it is an error.
    """
    turn_opt = opts.get("turn")
    if path.is_file():
        par = path
    else:
        pars = sorted(path.glob("*_par.txt"))
        if len(pars) != 1:
            raise PoseregError(f"{path}: expected one *_par.txt file, found {[p.name for p in pars]}")
        par = pars[0]
    root = par.parent
    latitude: dict[str, float] = {}
    ang = par.with_name(par.name.removesuffix("_par.txt") + "_ang.txt")
    if ang.is_file():
        for n, tokens in _text_rows(ang):
            if len(tokens) == 3:
                latitude[tokens[2]] = _numbers(tokens[:1], 1, f"{ang}: row {n}", "latitude longitude name")[0]
    rows = _text_rows(par)
    if not rows or len(rows[0][1]) != 1 or not rows[0][1][0].isdigit():
        raise PoseregError(f"{par}: row 1: expected the number of views")
    if int(rows[0][1][0]) != len(rows) - 1:
        raise PoseregError(f"{par}: row 1 says {rows[0][1][0]} views but {len(rows) - 1} follow")
    frames, turned = [], Counter()
    for n, tokens in rows[1:]:
        where = f"{par}: row {n}"
        if len(tokens) != 22:
            raise PoseregError(f"{where}: expected 'name k11..k33 r11..r33 t1 t2 t3' (22 fields), got {len(tokens)}")
        v = _numbers(tokens[1:], 21, where, "k11..k33 r11..r33 t1 t2 t3")
        K, R, t = v[:9].reshape(3, 3), v[9:18].reshape(3, 3), v[18:]
        if abs(K[0, 1]) > 1e-6 * K[0, 0]:
            raise PoseregError(f"{where}: K has skew {K[0, 1]}; expected a pinhole K")
        image_path = _image(root, tokens[0], where)
        image = io.read_image(image_path)
        height, width = image.shape[:2]
        turn = "none"
        if _needs_turn(K, width, height):
            turn = turn_opt
            if turn == "auto":
                if tokens[0] not in latitude:
                    raise PoseregError(
                        f"{where}: {tokens[0]} is {width}x{height} but its calibration is for a {height}x{width} "
                        f"frame; {ang.name} gives no latitude to tell the turn; set options.turn to ccw or cw")
                turn = "ccw" if latitude[tokens[0]] < 0 else "cw"
            if turn != "none":
                K, R, t = _turn_middlebury(K, R, t, turn, width, height)
        turned[turn] += 1
        U, _, Vt = np.linalg.svd(R)
        centre, quat = pose_from_world_to_camera(U @ Vt, t)
        frames.append(_Frame(name=_flat_name(tokens[0]), image=image, where=where, centre=centre,
                             quat=quat, K=K, extra={"turn": {"none": 0, "ccw": 90, "cw": -90}[turn]}))
    return _Source(frames, "m", {"frames_listed": len(frames), "turned_ccw": turned["ccw"],
                                 "turned_cw": turned["cw"], "intrinsics": "file"})


# --------------------------------------------------------------------------------- strecha


@_register("strecha", poses="the laser-scanned (LIDAR) ground truth of the multi-view benchmark")
def _read_strecha(path: Path, opts: _Options, every: int) -> _Source:
    """Strecha et al.'s multi-view benchmark (CVPR 2008: fountain-P11, Herz-Jesus-P8, castle-P19, ...):
    ``images/<name>`` and ``gt_dense_cameras/<name>.camera``, each holding K (3 rows), the radial distortion
    (3 numbers), R (3 rows: camera-to-world), the camera centre and the image size, in metres."""
    cameras = path / "gt_dense_cameras"
    files = sorted(cameras.glob("*.camera")) if cameras.is_dir() else []
    if not files:
        raise PoseregError(f"{path}: expected gt_dense_cameras/<image>.camera files beside images/")
    frames, distorted = [], 0
    for file in files:
        where = str(file)
        v = _numbers(file.read_text().split(), 26, where, "K (9), distortion (3), R (9), centre (3), width height")
        K, R, centre, size = v[:9].reshape(3, 3), v[12:21].reshape(3, 3), v[21:24], v[24:].astype(int)
        distorted += bool(np.any(v[9:12]))
        image_path = _image(path / "images", file.name.removesuffix(".camera"), where)
        if _image_size(image_path) != tuple(size):
            raise PoseregError(f"{where}: says {size[0]}x{size[1]}, but {image_path.name} is "
                               f"{'x'.join(map(str, _image_size(image_path)))}")
        U, _, Vt = np.linalg.svd(R)
        frames.append(_Frame(name=_flat_name(image_path.name), image=image_path, where=where, centre=centre,
                             quat=rotmat_to_quat(U @ Vt), K=K))
    if distorted:
        log.warning("strecha: %d of %d cameras have radial distortion, which is not undone", distorted, len(files))
    return _Source(frames, "m", {"frames_listed": len(frames), "intrinsics": "file", "distorted": distorted})


# ---------------------------------------------------------------------------------- colmap


@_register("colmap", ("images",), poses="the COLMAP model")
def _read_colmap(path: Path, opts: _Options, every: int) -> _Source:
    import pycolmap

    for part in ("cameras", "images"):
        if not any((path / f"{part}.{ext}").is_file() for ext in ("bin", "txt")):
            raise PoseregError(f"{path}: no {part}.bin or {part}.txt; expected a COLMAP model folder")
    try:
        rec = pycolmap.Reconstruction(str(path))
    except Exception as exc:  # pycolmap raises its own types for unreadable models
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise PoseregError(f"{path}: not a readable COLMAP model ({first})") from None
    if opts.get("images") is not None:
        root = Path(opts.get("images"))
        if not root.is_dir():
            raise PoseregError(f"options.images: {root} is not a folder")
    else:
        found = [p / "images" for p in (path, path.parent, path.parent.parent) if (p / "images").is_dir()]
        if not found:
            raise PoseregError(f"{path}: no images/ folder beside the model; set options.images")
        root = found[0]
    frames, unregistered, models = [], 0, Counter()
    for image in sorted(rec.images.values(), key=lambda im: im.name):
        if not image.has_pose:
            unregistered += 1
            continue
        where = f"{path}: image {image.image_id} ({image.name})"
        cam_from_world = image.cam_from_world()
        centre, quat = pose_from_world_to_camera(cam_from_world.rotation.matrix(), cam_from_world.translation)
        camera = rec.cameras[image.camera_id]
        models[camera.model_name] += 1
        frames.append(_Frame(
            name=_flat_name(image.name), image=_image(root, image.name, where), where=where,
            centre=centre, quat=quat, K=np.asarray(camera.calibration_matrix(), dtype=np.float64),
            sequence=str(PurePosixPath(image.name).parent).removeprefix("."),
        ))
    distorted = sorted(set(models) - {"PINHOLE", "SIMPLE_PINHOLE"})
    if distorted:
        log.warning("%s: camera models %s have distortion; only their K is kept", path, distorted)
    return _Source(frames, None, {"frames_listed": len(rec.images), "dropped_unregistered": unregistered,
                                  "camera_models": dict(models), "intrinsics": "file"})


# ------------------------------------------------------------------------------------ nerf

_GL_TO_CV = np.diag([1.0, -1.0, -1.0])  # camera axes: OpenGL (x right, y up, z back) -> OpenCV


@_register("nerf", poses="the NeRF transforms file")
def _read_nerf(path: Path, opts: _Options, every: int) -> _Source:
    if path.is_file():
        files, root = [(path, None)], path.parent
    else:
        root = path
        files = [(path / f"transforms_{s}.json", s) for s in ("train", "val", "test")
                 if (path / f"transforms_{s}.json").is_file()]
        if not files:
            files = [(path / "transforms.json", None)]
    frames, K, distorted = [], None, []
    for file, split in files:
        meta = io.read_json(file)
        if not isinstance(meta, dict) or not isinstance(meta.get("frames"), list):
            raise PoseregError(f"{file}: expected an object with a 'frames' list")
        for i, fr in enumerate(meta["frames"]):
            where = f"{file}: frames[{i}]"
            if not isinstance(fr, dict) or "file_path" not in fr or "transform_matrix" not in fr:
                raise PoseregError(f"{where}: expected 'file_path' and 'transform_matrix'")
            name = str(fr["file_path"]).replace("\\", "/")  # Windows tools write images\0001.jpg
            if not PurePosixPath(name).suffix:  # NeRF synthetic lists "./train/r_0" for r_0.png
                name += ".png"
            image = _image(root, name, where)
            try:
                M = np.array(fr["transform_matrix"], dtype=np.float64)
            except (TypeError, ValueError):
                M = np.zeros(0)
            if M.shape != (4, 4):
                raise PoseregError(f"{where}: transform_matrix is not a 4x4 matrix of numbers")
            if not np.isfinite(M).all():
                raise PoseregError(f"{where}: transform_matrix has non-finite values")
            frames.append(_Frame(
                name=_flat_name(name), image=image, where=where, centre=M[:3, 3],
                quat=_rotation(M[:3, :3] @ _GL_TO_CV, where),
                split=None if split is None else ("test" if split == "test" else "train"),
            ))
        if K is None and frames:
            K = _nerf_K(meta, file, frames[0].image)
        distortion = {k: meta[k] for k in ("k1", "k2", "k3", "k4", "p1", "p2") if _nonzero(meta.get(k))}
        if distortion:
            log.warning("%s: lens distortion %s is not undone; only the pinhole K is kept (undistort the images "
                        "first for exact poses)", file, distortion)
            distorted.append(file.name)
    if K is None:
        raise PoseregError(f"{root}: no frames in {[f.name for f, _ in files]}")
    return _Source(frames, None, {"frames_listed": len(frames), "intrinsics": "file",
                                  "splits": [s for _, s in files if s], "distortion_ignored": distorted}, K=K,
                   has_split=any(s is not None for _, s in files))


def _nonzero(value) -> bool:
    try:
        return float(value) != 0.0
    except (TypeError, ValueError):
        return False


def _nerf_K(meta: dict, file: Path, first_image: Path) -> np.ndarray:
    if "w" in meta and "h" in meta:
        width, height = float(meta["w"]), float(meta["h"])
    else:
        width, height = _image_size(first_image)
    if "fl_x" in meta:
        fx = float(meta["fl_x"])
    elif "camera_angle_x" in meta:
        fx = 0.5 * width / math.tan(0.5 * float(meta["camera_angle_x"]))
    else:
        raise PoseregError(f"{file}: no camera_angle_x or fl_x; expected the horizontal field of view")
    if "fl_y" in meta:
        fy = float(meta["fl_y"])
    elif "camera_angle_y" in meta:
        fy = 0.5 * height / math.tan(0.5 * float(meta["camera_angle_y"]))
    else:
        fy = fx
    K = _K(fx, fy, float(meta.get("cx", width / 2)), float(meta.get("cy", height / 2)))
    if not np.isfinite(K).all() or fx <= 0 or fy <= 0:
        raise PoseregError(f"{file}: camera intrinsics {K.round(3).tolist()} are not finite and positive")
    return K


# ------------------------------------------------------------------------------------- csv


@_register("csv", _INTRINSICS + ("images",), poses="the csv file")
def _read_csv(path: Path, opts: _Options, every: int) -> _Source:
    table = io.read_table(path, required=["image", *io.POSE_COLUMNS])
    io.check_poses(table, path)
    root = Path(opts.get("images")) if opts.get("images") is not None else path.parent
    has_split = "split" in table.columns
    if has_split:
        bad = ~table["split"].isin(["train", "test"])
        if bad.any():
            row = int(np.argmax(bad.to_numpy())) + 2
            raise PoseregError(f"{path}: row {row}: split {table['split'][row - 2]!r}; expected train or test")
    frames = []
    for i, row in table.iterrows():
        where = f"{path}: row {int(i) + 2}"
        q = row[io.QUATERNION].to_numpy(dtype=np.float64)
        frames.append(_Frame(
            name=_flat_name(row["image"]), image=_image(root, row["image"], where), where=where,
            centre=row[io.POSITION].to_numpy(dtype=np.float64),
            quat=normalize_quat(q),
            sequence=str(row["sequence"]) if "sequence" in table.columns and pd.notna(row["sequence"]) else "",
            split=row["split"] if has_split else None,
        ))
    src = _Source(frames, None, has_split=has_split)
    src.counts = {"frames_listed": len(frames), "intrinsics": _intrinsics(src, opts, path.parent, None)}
    return src


# ------------------------------------------------------------------------- images and video


def _fov_default(fov: float) -> Callable[[int, int], np.ndarray]:
    """The default K of a format without intrinsics: ``fov`` (``options.fov_deg``) across the width, centred."""
    return lambda width, height: _fov_K(width, height, fov)


@_register("images", (*_INTRINSICS, "fov_deg"), poses=None)
def _read_images(path: Path, opts: _Options, every: int) -> _Source:
    if not path.is_dir():
        raise PoseregError(f"{path}: not a folder of images")
    files = sorted(p for p in path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file())
    if not files:
        raise PoseregError(f"{path}: no images ({', '.join(IMAGE_SUFFIXES)})")
    frames = [_Frame(name=_flat_name(p.name), image=_image(path, p.name, str(p)), where=str(p)) for p in files]
    src = _Source(frames, None)
    default = _fov_default(float(opts.get("fov_deg")))
    src.counts = {"frames_listed": len(frames), "intrinsics": _intrinsics(src, opts, path, default)}
    return src


@_register("video", (*_INTRINSICS, "fov_deg"), poses=None)
def _read_video(path: Path, opts: _Options, every: int) -> _Source:
    if not path.is_file():
        raise PoseregError(f"{path}: not a video file")
    video = cv2.VideoCapture(str(path))
    if not video.isOpened():
        raise PoseregError(f"{path}: not a readable video (cv2.VideoCapture could not open it)")
    frames, index = [], 0
    try:
        while True:
            ok, bgr = video.read()
            if not ok:
                break
            if index % every == 0:
                seconds = video.get(cv2.CAP_PROP_POS_MSEC) / 1000  # of the frame just read
                frames.append(_Frame(name=f"frame_{index:06d}.png", image=cv2.cvtColor(bgr, cv2.COLOR_BGR2RGB),
                                     where=f"{path}: frame {index}",
                                     extra={"frame_index": index, "timestamp": seconds}))
            index += 1
    finally:
        video.release()
    if not frames:
        raise PoseregError(f"{path}: no frames could be decoded")
    src = _Source(frames, None, source="video", subsampled=True)
    default = _fov_default(float(opts.get("fov_deg")))
    src.counts = {"frames_listed": index, "intrinsics": _intrinsics(src, opts, path.parent, default)}
    return src


FORMATS = tuple(IMPORTERS.names())  # plus, cambridge, 7scenes, tum, middlebury, strecha, colmap, nerf, csv, images, video
OPTIONS = {imp.name: imp.options for imp in IMPORTERS.entries()}  # derived: change the @_register lines
