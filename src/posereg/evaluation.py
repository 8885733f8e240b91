"""The evaluate stage's work: every trained run predicts the test split, scored in real units."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import torch

from posereg import io
from posereg.data import centre_crop, load_depths
from posereg.errors import PoseregError
from posereg.inference import (checkpoint_target, load_checkpoint, load_size, model_images, predict_depth,
                               predict_standardized)
from posereg.metrics import Scoring, depth_metrics, predictions_table, score
from posereg.poses import PoseStats

DEPTH_EXAMPLES = 3  # predicted depth maps kept per depth model, for the report's figure


@dataclass
class TestSplit:
    """The test split as every run is scored on it: names, sequences and reference poses in real units."""

    names: list[str]
    sequences: np.ndarray
    ref_pos: np.ndarray
    ref_quat: np.ndarray
    frames: Path
    stats: PoseStats
    scoring: Scoring
    _images: dict = field(default_factory=dict, repr=False)

    @classmethod
    def read(cls, test_csv, frames, stats: PoseStats, scoring: Scoring) -> TestSplit:
        test = io.read_table(test_csv, ["image", "sequence", *io.POSE_COLUMNS])
        return cls(test["image"].tolist(), test["sequence"].to_numpy(), stats.destandardize(test[io.POSITION].to_numpy()),
                   test[io.QUATERNION].to_numpy(), Path(frames), stats, scoring)

    def images(self, ckpt: dict) -> torch.Tensor:
        """The test images as the model of ``ckpt`` sees them; decoded once per load size, crop and channels."""
        key = (load_size(ckpt), ckpt["image_size"], ckpt["in_channels"])
        if key not in self._images:
            self._images[key] = model_images(ckpt, [io.resolve_inside(self.frames / "frames", n) for n in self.names])
        return self._images[key]


@dataclass
class RunResult:
    table: pd.DataFrame  # predictions.csv
    metrics: dict  # metrics.json
    depths: list[tuple[str, np.ndarray]]  # (image name, predicted depth in mm), depth models only


def evaluate_run(model_path: str | Path, variant: str, split: TestSplit) -> RunResult:
    """One trained run on the test split: predictions de-standardised, pose (and depth) metrics."""
    model, ckpt = load_checkpoint(model_path, variant)
    images = split.images(ckpt)
    pred_pos, pred_q = checkpoint_target(ckpt).decode(predict_standardized(model, images, split.sequences), split.stats)
    table = predictions_table(split.names, pred_pos, pred_q, split.ref_pos, split.ref_quat)
    metrics = score(table, split.scoring, split.stats.units)
    depths = []
    if getattr(model, "predicts_depth", False) and (split.frames / "depth").is_dir():
        max_mm = ckpt["train"]["depth_max_mm"]
        pred = predict_depth(model, images, max_mm)
        ref = load_depths(split.frames / "depth", split.names, load_size(ckpt), max_mm)
        ref = centre_crop(ref, ckpt["image_size"]).numpy()[:, 0] * max_mm
        metrics.update(depth_metrics(pred, ref))
        depths = list(zip(split.names, pred))[:DEPTH_EXAMPLES]
    return RunResult(table, metrics, depths)


def write_run(result: RunResult, folder: Path) -> None:
    """results/variants/<variant>/seed<s>/: predictions.csv, metrics.json and depth/ (empty for pose-only models)."""
    (folder / "depth").mkdir(parents=True)
    for name, depth in result.depths:
        io.write_depth(depth, folder / "depth" / name)
    io.write_results(folder, result.table, result.metrics)


def combine_runs(position: RunResult, rotation: RunResult, split: TestSplit) -> RunResult:
    """One run of a combination: ``position``'s predicted positions with ``rotation``'s predicted rotations,
    scored as any run."""
    for part in (position, rotation):
        if part.table["image"].tolist() != split.names:
            raise PoseregError("combine: a part was not scored on this test split; expected the same images in order")
    pred_pos = position.table[io.PRED_POSITION].to_numpy(float)
    pred_q = rotation.table[io.PRED_QUATERNION].to_numpy(float)
    table = predictions_table(split.names, pred_pos, pred_q, split.ref_pos, split.ref_quat)
    return RunResult(table, score(table, split.scoring, split.stats.units), [])
