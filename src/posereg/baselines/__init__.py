"""The classical baselines the pose regressors are compared with, and what they share.

:data:`BASELINES` is their registry, in the order the report lists them, each with its ``label`` (a
table's column), ``needs`` (what it needs from the data to apply) and ``style`` (its line in every
figure: matplotlib colour, line style, width, marker); the entry's object is the module that holds it.
Each runs in the stage of its name (dvc.yaml), which writes ``results/<name>/``:

- **mean**, the chance baseline (the training split's mean pose): :mod:`posereg.chance`.
- **localize**, structure-based localisation in a map triangulated at the training poses (what
  hloc does): :mod:`posereg.baselines.localization`.
- **retrieve**, the pose of the most similar training images (Sattler et al., CVPR 2019):
  :mod:`posereg.baselines.retrieval`.

Here also: the flags and inputs every baseline stage shares (:func:`parse_baseline_args`), the split
every baseline reads (:func:`read_split`) and the scoring of its predictions (:func:`score`). An
image that a method cannot place gets a NaN pose: it stays in the predictions and counts as a
failure in :func:`posereg.metrics.summarize`.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from posereg import io
from posereg.chance import CHANCE
from posereg.errors import PoseregError
from posereg.metrics import Scoring, predictions_table, score as metrics_score
from posereg.poses import PoseStats
from posereg.registry import Registry

BASELINES = Registry("baseline")
BASELINES.add(CHANCE, "posereg.chance", label="chance (mean)", needs="the training split's poses",
              style={"color": "#000000", "linestyle": "--", "linewidth": 1.4, "marker": "X"})
BASELINES.add("localize", "posereg.baselines.localization", label="localize",
              needs="perspective images of one pinhole camera (camera.json)",
              style={"color": "#000080", "linestyle": ":", "linewidth": 1.8, "marker": "s"})
BASELINES.add("retrieve", "posereg.baselines.retrieval", label="retrieve", needs="the images",
              style={"color": "#7f7f7f", "linestyle": "-.", "linewidth": 1.3, "marker": "^"})


@dataclass
class SplitPoses:
    """Training and test images with their label poses in real units (de-standardised)."""

    train_names: list[str]
    train_centres: np.ndarray  # (N_train, 3)
    train_quats: np.ndarray  # (N_train, 4) w x y z
    test_names: list[str]
    test_centres: np.ndarray  # (N_test, 3)
    test_quats: np.ndarray  # (N_test, 4)
    units: str


def read_split(train_csv: str | Path, test_csv: str | Path, stats_json: str | Path) -> SplitPoses:
    """The split stage's tables, positions de-standardised with the standardize stage's stats.

    Quaternions are passed on as the tables hold them (unit, ``qw >= 0``, by the standardize
    stage), so a training pose can come back bit for bit.
    """
    stats = PoseStats.from_dict(io.read_json(stats_json))
    tables = []
    for path in (train_csv, test_csv):
        table = io.read_table(path, ["image", *io.POSE_COLUMNS])
        io.check_poses(table, path)
        if table.empty:
            raise PoseregError(f"{path}: no images; expected at least one row")
        tables.append(table)
    train, test = tables
    return SplitPoses(
        train["image"].tolist(), stats.destandardize(train[io.POSITION].to_numpy()),
        train[io.QUATERNION].to_numpy(dtype=np.float64),
        test["image"].tolist(), stats.destandardize(test[io.POSITION].to_numpy()),
        test[io.QUATERNION].to_numpy(dtype=np.float64),
        stats.units,
    )


def parse_baseline_args(ap: argparse.ArgumentParser) -> tuple[argparse.Namespace, SplitPoses, Scoring]:
    """``ap`` (a stage's own flags) with the flags every baseline stage takes, their paths given by dvc.yaml,
    parsed; with the split and the scoring they name."""
    ap.add_argument("--train", required=True)
    ap.add_argument("--test", required=True)
    ap.add_argument("--scoring", required=True, help="the thresholds (the scoring stage)")
    ap.add_argument("--stats", required=True)
    ap.add_argument("--capture", required=True)
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    return args, read_split(args.train, args.test, args.stats), Scoring.read(args.scoring, args.capture)


def score(split: SplitPoses, centres: np.ndarray, quats: np.ndarray, scoring: Scoring) -> tuple[pd.DataFrame, dict]:
    """predictions.csv's table and metrics.json's dict of predicted test poses.

    A failed image (non-finite predicted pose) keeps its row, with infinite errors, and counts
    as a failure in the metrics.
    """
    table = predictions_table(split.test_names, centres, quats, split.test_centres, split.test_quats)
    return table, metrics_score(table, scoring, split.units)
