"""The chance baseline ``mean``: every test image gets the training split's mean pose.

It is the floor every learned method is judged by: a regressor that has learned nothing about
its input, fitted with an L2 loss, converges to it. The position is the arithmetic mean of the
training centres; the rotation is the chordal L2 mean of the training rotations, which for
unit quaternions is the eigenvector of the largest eigenvalue of ``sum_i q_i q_i^T`` (Markley
et al. 2007), blind to the sign of each ``q_i``.
"""

from __future__ import annotations

import numpy as np

from posereg.geometry import normalize_quat

CHANCE = "mean"  # the chance baseline's name in posereg.baselines.BASELINES: stages/mean.py writes results/mean/


def chordal_mean_quaternion(quats: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """The (weighted) chordal L2 mean (w x y z, ``qw >= 0``) of unit quaternions (n, 4).

    The eigenvector of the largest eigenvalue of ``sum_i w_i q_i q_i^T`` (Markley et al. 2007).
    """
    q = normalize_quat(np.asarray(quats, dtype=np.float64))
    w = np.ones(len(q)) if weights is None else np.asarray(weights, dtype=np.float64)
    _, vectors = np.linalg.eigh((w[:, None] * q).T @ q)  # eigenvalues ascending
    return normalize_quat(vectors[:, -1])


def mean_pose(centres: np.ndarray, quats: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(3,) mean centre and (4,) chordal mean quaternion of the training poses."""
    return np.asarray(centres, dtype=np.float64).mean(axis=0), chordal_mean_quaternion(quats)
