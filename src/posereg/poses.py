"""Pose standardisation: z-scored positions per axis, unit quaternions with ``qw >= 0``.

The SpaceYNet thesis (§3) z-scores the pose labels before training. A planar robot's height never changes,
so an axis whose spread is zero is flagged and only centred, never divided by its spread. So is
an axis whose spread is below ``min_relative_spread`` of the widest axis's: a robot's height as
SfM labels it (SfM's error: 7.5 mm against 1.43 m across the room), a probe slid along the arm
off its axis (1 mm of tracker noise). So, where the labels' own error is known (``label_error`` in
sfm.json: SfM against the renderer, a simulated tracker against the true poses), is an axis whose
spread is under ``min_spread_over_noise`` x that error per axis: a rotation-only sweep's three
position axes, all tracker noise, none narrower than the others. z-scored, that error became a
target as large as the real motion, which the network spent its steps on (a departure from the
thesis, whose constant height came from odometry, exactly constant).
The ultrasound PoseNet thesis regresses raw positions (cm): ``standardize.method: none`` keeps them as they are
(mean 0, std 1 in stats.json), except that a flagged axis is still centred.
"""

from __future__ import annotations

import logging
from dataclasses import asdict, dataclass

import numpy as np
import pandas as pd

from posereg import io
from posereg.errors import PoseregError
from posereg.geometry import normalize_quat, rotation_error_deg
from posereg.settings import Standardize

log = logging.getLogger("posereg.poses")

AXES = ("x", "y", "z")
# the median length of a 3-D error of independent N(0, sigma^2) axes, in sigmas: sqrt of chi2(3)'s median
# (tests/test_poses_split.py checks it against scipy.stats.chi2, whose import would cost every stage ~1 s)
MEDIAN_NORM_3D = 1.5381722544550522
# rotations closer than this to each other are the same rotation, written out to a csv's precision
ROTATION_TOL_DEG = 1e-4


def axis_noise(label_error: dict | None) -> float | None:
    """The labels' error per position axis (sigma, data units) from their median 3-D error against the truth
    (``label_error["position_median"]``), taken as isotropic Gaussian; None where the truth is unknown."""
    median = (label_error or {}).get("position_median")
    return None if median is None else float(median) / MEDIAN_NORM_3D


def rotation_noise(label_error: dict | None) -> float | None:
    """The labels' median rotation error in degrees (``label_error["rotation_median_deg"]``), None where unknown."""
    median = (label_error or {}).get("rotation_median_deg")
    return None if median is None else float(median)


@dataclass(frozen=True)
class PoseStats:
    mean: list[float]
    std: list[float]
    zero_spread: list[bool]
    units: str

    @classmethod
    def fit(cls, positions: np.ndarray, units: str, cfg: Standardize, noise: float | None,
            rel_tol: float = 1e-9) -> "PoseStats":
        """``zero_spread`` flags the axes with no spread (to ``rel_tol`` of the largest coordinate), those
        whose spread is below ``cfg.min_relative_spread`` of the widest axis's, and, where the labels' error
        per axis (``noise``, a std) is known, those whose spread is below ``cfg.min_spread_over_noise`` x it."""
        positions = np.asarray(positions, dtype=np.float64)
        if len(positions) == 0:
            raise PoseregError("standardize: no registered poses to compute statistics from")
        mean = positions.mean(axis=0)
        std = positions.std(axis=0)
        scale = max(1.0, float(np.abs(positions).max()))
        zero = (std <= rel_tol * scale) | (std < cfg.min_relative_spread * std.max())
        if noise is not None:
            zero |= std < cfg.min_spread_over_noise * noise
        if zero.all():  # a rotation-only sweep: nothing to learn in position, which is then not judged
            log.warning("standardize: every position axis has zero spread over %d poses (all at %s): a "
                        "rotation-only capture; positions are centred only", len(positions), mean.tolist())
        if cfg.method == "none":  # raw, but a flagged axis is still centred: it is predicted at its mean (targets)
            return cls(np.where(zero, mean, 0.0).tolist(), [1.0] * 3, zero.tolist(), units)
        return cls(mean.tolist(), np.where(zero, 1.0, std).tolist(), zero.tolist(), units)

    @classmethod
    def from_dict(cls, d: dict) -> "PoseStats":
        return cls(list(d["mean"]), list(d["std"]), list(d["zero_spread"]), d["units"])

    def to_dict(self) -> dict:
        return asdict(self)

    @property
    def constant_axes(self) -> list[str]:
        """The position axes with zero spread (centred, not scaled), e.g. all three for a rotation-only sweep."""
        return [a for a, zero in zip(AXES, self.zero_spread) if zero]

    def standardize(self, positions: np.ndarray) -> np.ndarray:
        return (np.asarray(positions, dtype=np.float64) - self.mean) / self.std

    def destandardize(self, z: np.ndarray) -> np.ndarray:
        return np.asarray(z, dtype=np.float64) * self.std + self.mean


def rotation_spread_deg(quats: np.ndarray) -> float:
    """The largest angle between any frame's rotation and the first frame's, in degrees (0 for one frame)."""
    quats = np.asarray(quats, dtype=np.float64)
    return float(rotation_error_deg(quats, quats[:1]).max()) if len(quats) else 0.0


def check_something_to_learn(stats: PoseStats, quats: np.ndarray, capture: str,
                             rotation_noise_deg: float | None, cfg: Standardize) -> None:
    """Refuse labels where neither the position nor the rotation moves: every position axis flagged as of
    zero or noise-level spread (:meth:`PoseStats.fit`) and every rotation within ``ROTATION_TOL_DEG`` of the
    first one (or under ``cfg.min_spread_over_noise`` x the labels' own rotation error, where known)."""
    floor = ROTATION_TOL_DEG
    if rotation_noise_deg is not None:
        floor = max(floor, cfg.min_spread_over_noise * rotation_noise_deg)
    spread = rotation_spread_deg(quats)
    if all(stats.zero_spread) and spread <= floor:
        raise PoseregError(
            f"standardize: capture {capture}: all {len(quats)} labelled frames have the same position (axes "
            f"{', '.join(stats.constant_axes)} of zero or noise-level spread) and the same rotation (within "
            f"{spread:.2g} deg): nothing to learn; expected the position or the rotation to vary between frames")


def standardize_table(table: pd.DataFrame, units: str, cfg: Standardize, noise: float | None,
                      capture: str = "", rotation_noise_deg: float | None = None) -> tuple[pd.DataFrame, PoseStats]:
    """z-score (``cfg.method``) the registered rows' positions and normalise their quaternions; a capture
    with nothing to learn (:func:`check_something_to_learn`) is refused, named by ``capture``."""
    registered = table["registered"].astype(bool)
    out = table.copy()
    stats = PoseStats.fit(table.loc[registered, io.POSITION].to_numpy(), units, cfg, noise)
    check_something_to_learn(stats, table.loc[registered, io.QUATERNION].to_numpy(), capture,
                             rotation_noise_deg, cfg)
    out.loc[registered, io.POSITION] = stats.standardize(table.loc[registered, io.POSITION].to_numpy())
    out.loc[registered, io.QUATERNION] = normalize_quat(table.loc[registered, io.QUATERNION].to_numpy())
    return out, stats


def split_closeness(train_pos: np.ndarray, train_q: np.ndarray, test_pos: np.ndarray, test_q: np.ndarray,
                    block: int = 256) -> dict:
    """What a split allows: the scene's extent and how near each test frame is to the training frames.

    ``extent``: the diagonal of the bounding box of every frame's position (data units). Per test
    frame the distance to the nearest training position and, separately, the angle to the nearest
    training rotation; their medians. A random split of a continuous sweep puts a training frame
    next to almost every test frame, which a regressor (and retrieval) can exploit.
    """
    train_pos, test_pos = np.asarray(train_pos, dtype=np.float64), np.asarray(test_pos, dtype=np.float64)
    train_q, test_q = np.asarray(train_q, dtype=np.float64), np.asarray(test_q, dtype=np.float64)
    near_pos, near_deg = [], []
    for start in range(0, len(test_pos), block):
        p, q = test_pos[start:start + block], test_q[start:start + block]
        near_pos.append(np.min(np.linalg.norm(p[:, None] - train_pos[None], axis=2), axis=1))
        near_deg.append(np.min(rotation_error_deg(q[:, None], train_q[None]), axis=1))
    everything = np.vstack([train_pos, test_pos])
    return {"extent": float(np.linalg.norm(everything.max(axis=0) - everything.min(axis=0))),
            "nearest_train_position_median": float(np.median(np.concatenate(near_pos))),
            "nearest_train_rotation_deg_median": float(np.median(np.concatenate(near_deg)))}
