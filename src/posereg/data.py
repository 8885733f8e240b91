"""Train/test splits and the image tensors that training and evaluation read."""

from __future__ import annotations

import tempfile
from pathlib import Path

import cv2
import numpy as np
import pandas as pd
import torch

from posereg import io
from posereg.errors import PoseregError
from posereg.settings import Split


def split_indices(n: int, settings: Split) -> tuple[np.ndarray, np.ndarray]:
    """Train and test row indices (sorted) for ``n`` frames in sequence order.

    ``random`` shuffles frames; ``blocks`` cuts the sequence into runs of ``block_size``
    frames and assigns whole runs, so a test frame's neighbours are mostly test frames too (``given``, the data
    set's own split, is :func:`split_table`'s).
    """
    train_fraction, strategy, block_size = settings.train_fraction, settings.strategy, settings.block_size
    rng = np.random.default_rng(settings.seed)
    n_train = int(round(train_fraction * n))
    if n_train < 1 or n_train > n - 1:
        raise PoseregError(
            f"split: train_fraction {train_fraction} of {n} usable frames leaves "
            f"{n_train} for training and {n - n_train} for test; expected both sides non-empty"
        )
    if strategy == "random":
        order = rng.permutation(n)
        return np.sort(order[:n_train]), np.sort(order[n_train:])
    blocks = [np.arange(s, min(s + block_size, n)) for s in range(0, n, block_size)]
    if len(blocks) < 2:
        raise PoseregError(
            f"split.block_size: {block_size} makes one block of {n} frames; expected at least two blocks"
        )
    test: list[int] = []
    n_test = n - n_train
    for b in rng.permutation(len(blocks)):
        if len(test) >= n_test:
            break
        test.extend(blocks[b][: n_test - len(test)].tolist())
    test_idx = np.sort(np.array(test))
    train_idx = np.setdiff1d(np.arange(n), test_idx)
    return train_idx, test_idx


def split_table(table: pd.DataFrame, settings: Split):
    """Split the registered rows of ``table``; returns (train, test, summary)."""
    strategy = settings.strategy
    registered = table["registered"].astype(bool)
    usable = table[registered].sort_values(["sequence", "t"], kind="stable").reset_index(drop=True)
    if strategy == "given":  # the data set's own split (capture.folder.keep_split)
        if "split" not in usable.columns:
            raise PoseregError("split.strategy: 'given' needs a data set that brings its own split "
                               "(an importer with capture.folder.keep_split: true); this capture has none")
        train_idx = np.flatnonzero(usable["split"].to_numpy() == "train")
        test_idx = np.flatnonzero(usable["split"].to_numpy() == "test")
        if len(train_idx) == 0 or len(test_idx) == 0:
            raise PoseregError(f"split: the given split has {len(train_idx)} train and {len(test_idx)} test frames; "
                               "expected both sides non-empty")
    else:
        train_idx, test_idx = split_indices(len(usable), settings)
    summary = {
        "strategy": strategy, "train_fraction": settings.train_fraction, "seed": settings.seed,
        "train": len(train_idx), "test": len(test_idx),
        "excluded_unregistered": table.loc[~registered, "image"].tolist(),
    }
    if strategy == "blocks":
        summary["block_size"] = settings.block_size
    return usable.iloc[train_idx], usable.iloc[test_idx], summary


def windows(groups: np.ndarray, rows: np.ndarray, length: int) -> np.ndarray:
    """Sliding windows (W, length) of consecutive ``rows`` that stay inside one sequence."""
    if length == 1:
        return rows[:, None]
    out = []
    for g in np.unique(groups[rows]):
        members = rows[groups[rows] == g]
        out += [members[s : s + length] for s in range(len(members) - length + 1)]
    if not out:
        raise PoseregError(f"train: no sequence has {length} frames for a window of sequence_window={length}")
    return np.stack(out)


def covering_windows(groups: np.ndarray, length: int) -> tuple[np.ndarray, np.ndarray]:
    """For every row, a window of ``length`` rows of its sequence containing it, and its offset there."""
    rows = np.arange(len(groups))
    win = np.empty((len(rows), length), dtype=np.int64)
    offset = np.empty(len(rows), dtype=np.int64)
    for g in np.unique(groups):
        members = rows[groups == g]
        if len(members) < length:
            raise PoseregError(f"sequence {g} has {len(members)} frames, fewer than sequence_window={length}")
        for k, r in enumerate(members):
            start = min(max(k - length + 1, 0), len(members) - length)
            win[r] = members[start : start + length]
            offset[r] = k - start
    return win, offset


def load_images(frames_dir: Path, names: list[str], size: int, channels: int | None = None,
                max_mib: float | None = None) -> torch.Tensor:
    """Frames listed by name under ``frames_dir``, as :func:`load_image_files` gives them."""
    return load_image_files([io.resolve_inside(frames_dir, n) for n in names], size, channels, max_mib)


def load_image_files(paths: list[Path], size: int, channels: int | None = None,
                     max_mib: float | None = None) -> torch.Tensor:
    """Images decoded once and resized to ``size x size``: a (N, C, size, size) uint8 tensor.

    ``channels`` 3 (RGB) or 1 (grayscale); None takes it from the first image. Where the tensor would
    exceed ``max_mib`` MiB (``train.images_in_memory_mib``) it lives in a memory-mapped temporary file
    instead (:func:`disk_array`): the same bytes, so the same batches and results, with only the pages in
    use resident.
    """
    if channels is None:
        channels = 1 if paths and io.read_image(paths[0], cv2.IMREAD_UNCHANGED).ndim == 2 else 3
    flags = cv2.IMREAD_COLOR if channels == 3 else cv2.IMREAD_GRAYSCALE
    shape = (len(paths), channels, size, size)
    fits = max_mib is None or np.prod(shape) <= max_mib * 2**20
    out = np.empty(shape, dtype=np.uint8) if fits else disk_array(shape)
    for i, path in enumerate(paths):
        img = io.read_image(path, flags)
        img = cv2.resize(img, (size, size), interpolation=cv2.INTER_AREA)
        out[i] = img.reshape(size, size, channels).transpose(2, 0, 1)
    return torch.from_numpy(out)


def disk_array(shape: tuple[int, ...]) -> np.ndarray:
    """A writable uint8 array of ``shape`` in an anonymous temporary file (unlinked at once; the mapping
    keeps it until the array is gone), for data larger than the memory it may take."""
    with tempfile.TemporaryFile() as f:
        return np.memmap(f, dtype=np.uint8, mode="w+", shape=shape)


# Pixels enter every network centred: x / 255 in [0, 1], minus PIXEL_MEAN, over PIXEL_STD (about the
# spread of natural images), so [-2, 2]. PoseNet subtracted a mean image (Kendall et al. 2015); the
# seeds' networks without batch norm (GoogLeNet with LRN, SpaceYNet, the capsule nets) fed [0, 1]
# pixels stay near their initial output or die: every first-layer unit sees a large common offset.
# Batch-normalised networks are unaffected (their first BN removes any affine input change).
PIXEL_MEAN = 0.5
PIXEL_STD = 0.25
PIXELS = {"mean": PIXEL_MEAN, "std": PIXEL_STD}  # recorded in every model file


def centre_crop(images: torch.Tensor, size: int) -> torch.Tensor:
    """The central ``size x size`` of (..., H, W) images (the evaluation view of random-crop training)."""
    top, left = (images.shape[-2] - size) // 2, (images.shape[-1] - size) // 2
    return images[..., top : top + size, left : left + size]


def random_crops(images: torch.Tensor, size: int, generator: torch.Generator,
                 depth: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor | None]:
    """One random ``size x size`` crop per image of (B, [T,] C, H, W), the same place in its depth map.

    The PoseCap thesis (after PoseNet, Kendall et al. 2015) trains on random crops (loadSize 56 -> fineSize 48)
    and tests on the centre crop; a window of a sequence model is cropped as one.
    """
    b, (h, w) = images.shape[0], images.shape[-2:]
    tops = torch.randint(0, h - size + 1, (b,), generator=generator).tolist()
    lefts = torch.randint(0, w - size + 1, (b,), generator=generator).tolist()
    crop = lambda x: torch.stack([x[i, ..., t : t + size, left : left + size] for i, (t, left) in enumerate(zip(tops, lefts))])  # noqa: E731
    return crop(images), None if depth is None else crop(depth)


def to_input(batch_u8: torch.Tensor) -> torch.Tensor:
    """uint8 images to the network's input: ``(x / 255 - PIXEL_MEAN) / PIXEL_STD``."""
    return normalize_unit(batch_u8.float().div_(255.0))


def normalize_unit(x: torch.Tensor) -> torch.Tensor:
    """Images in [0, 1] (as the feature visualisations optimise them) to the network's input."""
    return (x - PIXEL_MEAN) / PIXEL_STD


def pose_targets(table: pd.DataFrame) -> torch.Tensor:
    """(N, 7) float32 targets: standardised position then unit quaternion."""
    return torch.from_numpy(table[io.POSE_COLUMNS].to_numpy(dtype=np.float32))


def load_depths(depth_dir: Path, names: list[str], size: int, max_mm: float) -> torch.Tensor:
    """Depth maps resized (nearest) to ``size x size`` and scaled to [0, 1] by ``max_mm``: (N, 1, size, size)."""
    out = np.empty((len(names), 1, size, size), dtype=np.float32)
    for i, name in enumerate(names):
        depth = io.read_depth(io.resolve_inside(depth_dir, name))
        out[i, 0] = cv2.resize(depth, (size, size), interpolation=cv2.INTER_NEAREST)
    return torch.from_numpy(np.clip(out / max_mm, 0.0, 1.0))
