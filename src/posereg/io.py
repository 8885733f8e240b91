"""File formats, in one place: pose tables, JSON, camera intrinsics, images and depth maps."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any, Iterable

import cv2
import numpy as np
import pandas as pd

from posereg.errors import PoseregError

POSITION = ["tx", "ty", "tz"]
QUATERNION = ["qw", "qx", "qy", "qz"]
POSE_COLUMNS = POSITION + QUATERNION
# predictions.csv (every method's): per test image the predicted and the reference pose, both errors
PRED_POSITION, PRED_QUATERNION = [f"pred_{c}" for c in POSITION], [f"pred_{c}" for c in QUATERNION]
REF_POSITION, REF_QUATERNION = [f"ref_{c}" for c in POSITION], [f"ref_{c}" for c in QUATERNION]
ERRORS = ["position_error", "rotation_error_deg"]
TIMING = "timing.json"  # dvclive/<variant>/seed<s>/timing.json: a training run's wall time in seconds
PREDICTION_COLUMNS = ["image", *PRED_POSITION, *PRED_QUATERNION, *REF_POSITION, *REF_QUATERNION, *ERRORS]
FLOAT_FORMAT = "%.10g"


def read_table(path: str | Path, required: Iterable[str] = ("image",)) -> pd.DataFrame:
    """A CSV table with the ``required`` columns, unique image names and string image names."""
    path = Path(path)
    try:
        df = pd.read_csv(path, dtype={"image": str})
    except FileNotFoundError:
        raise PoseregError(f"{path}: file not found") from None
    except (pd.errors.EmptyDataError, pd.errors.ParserError, UnicodeDecodeError) as exc:
        raise PoseregError(f"{path}: not a readable CSV table ({str(exc).splitlines()[0]})") from None
    missing = [c for c in required if c not in df.columns]
    if missing:
        raise PoseregError(f"{path}: missing columns {missing}; has {list(df.columns)}")
    if "image" in df.columns:
        dup = df["image"][df["image"].duplicated()]
        if len(dup):
            row = int(dup.index[0]) + 2
            raise PoseregError(f"{path}: row {row}: duplicate image name {dup.iloc[0]!r}")
    return df


def check_poses(df: pd.DataFrame, path: str | Path, rows: pd.Series | None = None) -> None:
    """Fail on the first row (of ``rows``, default all) whose pose is not finite or whose quaternion is ~zero."""
    sub = df if rows is None else df[rows]
    values = sub[POSE_COLUMNS].to_numpy(dtype=np.float64)
    bad = ~np.isfinite(values).all(axis=1)
    norm = np.linalg.norm(values[:, 3:], axis=1)
    bad |= ~(norm > 1e-6)
    if bad.any():
        i = int(np.argmax(bad))
        row = int(sub.index[i]) + 2
        raise PoseregError(
            f"{path}: row {row} ({sub['image'].iloc[i]}): pose {values[i].tolist()} is not finite "
            "or has a zero quaternion; expected finite tx ty tz and a non-zero qw qx qy qz"
        )


def write_table(df: pd.DataFrame, path: str | Path) -> None:
    df.to_csv(path, index=False, float_format=FLOAT_FORMAT, lineterminator="\n")


def _clean(obj: Any) -> Any:
    # JSON has no NaN/inf: write them as null so every metrics file is valid JSON.
    if isinstance(obj, dict):
        return {str(k): _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        value = float(obj)
        return round(value, 10) if math.isfinite(value) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def write_json(obj: Any, path: str | Path) -> None:
    with open(path, "w") as f:
        json.dump(_clean(obj), f, indent=2, sort_keys=True)
        f.write("\n")


def write_results(folder: Path, table: pd.DataFrame, metrics: dict) -> None:
    """A method's results folder (evaluate, localize, retrieve): predictions.csv and metrics.json."""
    write_table(table, folder / "predictions.csv")
    write_json(metrics, folder / "metrics.json")


def read_json(path: str | Path) -> Any:
    path = Path(path)
    try:
        with open(path) as f:
            return json.load(f)
    except FileNotFoundError:
        raise PoseregError(f"{path}: file not found") from None
    except json.JSONDecodeError as exc:
        raise PoseregError(f"{path}: not valid JSON ({exc})") from None


CAMERA_KEYS = ("model", "width", "height", "fx", "fy", "cx", "cy")


def read_camera(path: str | Path) -> dict:
    cam = read_json(path)
    missing = [k for k in CAMERA_KEYS if not isinstance(cam, dict) or k not in cam]
    if missing:
        raise PoseregError(f"{path}: missing camera keys {missing}; expected {list(CAMERA_KEYS)}")
    return cam


def frame_cameras(table: pd.DataFrame, camera: dict) -> dict[str, dict] | None:
    """Per image, its own camera.json dict where frames.csv carries per-frame intrinsics (``fx fy cx cy``
    columns: a data set whose views differ, e.g. Middlebury's turned views); None where one camera fits all."""
    keys = ["fx", "fy", "cx", "cy"]
    if not set(keys) <= set(table.columns):
        return None
    return {name: {**camera, **dict(zip(keys, map(float, row)))}
            for name, row in zip(table["image"], table[keys].to_numpy(dtype=np.float64))}


def camera_matrix(cam: dict) -> np.ndarray:
    return np.array([[cam["fx"], 0.0, cam["cx"]], [0.0, cam["fy"], cam["cy"]], [0.0, 0.0, 1.0]])


def resolve_inside(root: str | Path, name: str) -> Path:
    """``root / name``, refusing names that escape ``root`` (``../x``, absolute paths, symlinks out)."""
    root = Path(root).resolve()
    path = (root / name).resolve()
    if Path(name).is_absolute() or not path.is_relative_to(root):
        raise PoseregError(f"{name!r}: path escapes the data folder {root}")
    return path


def read_image(path: str | Path, flags: int = cv2.IMREAD_COLOR, rgb: bool = True) -> np.ndarray:
    """An image (RGB for colour unless ``rgb`` is False: OpenCV's BGR), or one clear error naming the file."""
    path = Path(path)
    if not path.is_file():
        raise PoseregError(f"{path}: image file not found")
    img = cv2.imread(str(path), flags)
    if img is None or img.size == 0:
        raise PoseregError(f"{path}: not a readable image (empty, truncated or not an image)")
    if img.ndim == 3 and img.shape[2] == 3 and rgb:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2RGB)
    return img


def write_image(img: np.ndarray, path: str | Path, rgb: bool = True) -> None:
    out = cv2.cvtColor(img, cv2.COLOR_RGB2BGR) if img.ndim == 3 and img.shape[2] == 3 and rgb else img
    if not cv2.imwrite(str(path), out):
        raise PoseregError(f"{path}: could not write image")


def read_depth(path: str | Path) -> np.ndarray:
    """A 16-bit PNG depth map in millimetres, as float32 (0 = no depth)."""
    depth = read_image(path, cv2.IMREAD_UNCHANGED)
    if depth.dtype != np.uint16 or depth.ndim != 2:
        raise PoseregError(f"{path}: expected a single-channel 16-bit depth PNG, got {depth.dtype} {depth.shape}")
    return depth.astype(np.float32)


def write_depth(depth_mm: np.ndarray, path: str | Path) -> None:
    write_image(np.clip(np.round(depth_mm), 0, 65535).astype(np.uint16), path)
