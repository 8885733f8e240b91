"""Loading a trained variant and predicting poses, in real units, for images."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import torch

from posereg import io
from posereg.data import PIXELS, centre_crop, covering_windows, load_image_files, to_input
from posereg.errors import PoseregError
from posereg.models import create_model
from posereg.poses import PoseStats
from posereg.targets import PoseTarget


def load_checkpoint(path: str | Path, variant: str | None = None) -> tuple[torch.nn.Module, dict]:
    """The model saved at ``path`` (in eval mode) and its checkpoint dict."""
    path = Path(path)
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise PoseregError(f"{path}: model file not found") from None
    except Exception as exc:  # torch raises many types for a corrupt or foreign file
        raise PoseregError(f"{path}: not a posereg model file ({type(exc).__name__})") from None
    if not isinstance(ckpt, dict) or "state_dict" not in ckpt or "arch" not in ckpt:
        raise PoseregError(f"{path}: not a posereg model file (no state_dict/arch)")
    if ckpt.get("pixels") != PIXELS:
        raise PoseregError(f"{path}: trained on pixels scaled as {ckpt.get('pixels', '[0, 1]')}, this version feeds "
                           f"{PIXELS}; expected a model trained by this version (dvc repro retrains it)")
    if variant is not None and ckpt.get("variant") != variant:
        raise PoseregError(f"{path}: holds variant {ckpt.get('variant')!r}, expected {variant!r}")
    model = create_model(ckpt["arch"], **{**ckpt["options"], "in_channels": ckpt["in_channels"]})
    model.load_state_dict(ckpt["state_dict"])
    # channels-last, as it trained: 1.5-1.8x the NCHW forward on the CPU (docs/performance.md), the same poses to 1e-6
    model.to(memory_format=torch.channels_last).eval()
    return model, ckpt


@torch.no_grad()
def predict_standardized(
    model: torch.nn.Module, images: torch.Tensor, groups: np.ndarray | None = None, batch_size: int = 16
) -> np.ndarray:
    """(N, 7) raw network poses for uint8 images (N, C, H, W), in fp32.

    A sequence model (``sequence_window > 1``) sees, for each image, a window of that many
    consecutive images of its sequence (``groups``: the sequence id of each row, rows in order).
    """
    window = int(getattr(model, "sequence_window", 1))
    if window == 1:
        outs = [model(to_input(images[s : s + batch_size]).contiguous(memory_format=torch.channels_last))["pose"].float()
                for s in range(0, len(images), batch_size)]
        return torch.cat(outs).numpy().astype(np.float64)
    win, offset = covering_windows(np.zeros(len(images), int) if groups is None else np.asarray(groups), window)
    outs = []
    for s in range(0, len(win), batch_size):
        idx = torch.from_numpy(win[s : s + batch_size])
        pose = model(to_input(images[idx]))["pose"].float()  # (b, T, 7)
        outs.append(pose[torch.arange(len(idx)), torch.from_numpy(offset[s : s + batch_size])])
    return torch.cat(outs).numpy().astype(np.float64)


def load_size(ckpt: dict) -> int:
    """The size the model of ``ckpt`` decodes images (and depth) at before its centre crop to ``image_size``."""
    return ckpt.get("load_size", ckpt["image_size"])


def model_images(ckpt: dict, paths: list[Path]) -> torch.Tensor:
    """Images as the model of ``ckpt`` sees them at test time: decoded at its load size, centre-cropped."""
    return centre_crop(load_image_files(paths, load_size(ckpt), ckpt["in_channels"]), ckpt["image_size"])


def checkpoint_target(ckpt: dict) -> PoseTarget:
    """The pose target a checkpoint's network regressed (``train.target`` and its reference)."""
    return PoseTarget.from_dict(ckpt.get("target"))


def predict_images(model_path: str | Path, image_paths: list[str | Path]) -> pd.DataFrame:
    """Poses, in real units, of new images under the model saved at ``model_path``.

    A sequence model sees the images as one sequence, in the order given.
    """
    model, ckpt = load_checkpoint(model_path)
    images = model_images(ckpt, [Path(p) for p in image_paths])
    pos, q = checkpoint_target(ckpt).decode(predict_standardized(model, images), PoseStats.from_dict(ckpt["stats"]))
    df = pd.DataFrame({"image": [str(p) for p in image_paths]})
    df[io.POSE_COLUMNS] = np.hstack([pos, q])
    return df


@torch.no_grad()
def predict_depth(model: torch.nn.Module, images: torch.Tensor, max_mm: float, batch_size: int = 16) -> np.ndarray:
    """(N, H, W) depth in mm of a depth-predicting model, its [0, 1] output scaled back by ``max_mm``."""
    outs = [model(to_input(images[s : s + batch_size]))["depth"].float()[:, 0] for s in range(0, len(images), batch_size)]
    return torch.cat(outs).numpy() * max_mm
