"""The chance baseline: the training split's mean pose, against independent formulas."""

import numpy as np
import pycolmap
import pytest
from scipy.spatial.transform import Rotation

from posereg.chance import chordal_mean_quaternion, mean_pose
from posereg.geometry import rotation_error_deg


def test_mean_of_rotations_about_one_axis_has_a_closed_form():
    # Rotations about z lie on the circle (cos a/2, sin a/2) of the (w, z) plane; the top eigenvector of
    # the 2x2 scatter [[Σc², Σcs], [Σcs, Σs²]] is at the angle θ = atan2(2Σcs, Σc² − Σs²) / 2.
    angles = np.radians([10.0, 20.0, 60.0, 175.0])
    c, s = np.cos(angles / 2), np.sin(angles / 2)
    q = np.column_stack([c, np.zeros(4), np.zeros(4), s])
    theta = 0.5 * np.arctan2(2 * (c * s).sum(), (c * c).sum() - (s * s).sum())
    mean = chordal_mean_quaternion(q)
    assert mean == pytest.approx([np.cos(theta), 0.0, 0.0, np.sin(theta)], abs=1e-12)


def test_sign_of_each_quaternion_does_not_matter_and_matches_pycolmap():
    rng = np.random.default_rng(3)
    base = Rotation.from_euler("xyz", [20, -40, 70], degrees=True)
    rots = base * Rotation.from_rotvec(rng.normal(0, 0.2, (50, 3)))
    q = rots.as_quat(scalar_first=True)
    flipped = q * rng.choice([-1.0, 1.0], (50, 1))
    mean = chordal_mean_quaternion(flipped)
    assert mean[0] >= 0
    assert rotation_error_deg(mean[None], chordal_mean_quaternion(q)[None])[0] == pytest.approx(0, abs=1e-4)
    xyzw = pycolmap.average_quaternions([pycolmap.Rotation3d(np.r_[v[1:], v[:1]]) for v in q], [1.0] * len(q)).quat
    assert rotation_error_deg(mean[None], np.r_[xyzw[3], xyzw[:3]][None])[0] == pytest.approx(0, abs=1e-4)
    # scipy's Rotation.mean is the same chordal L2 mean
    assert rotation_error_deg(mean[None], rots.mean().as_quat(scalar_first=True)[None])[0] == pytest.approx(0, abs=1e-4)


def test_mean_pose_position_is_the_arithmetic_mean():
    centres = np.array([[0.0, 0, 0], [2, 0, 0], [1, 3, -3]])
    q = np.tile([1.0, 0, 0, 0], (3, 1))
    pos, quat = mean_pose(centres, q)
    assert pos == pytest.approx([1.0, 1.0, -1.0])
    assert quat == pytest.approx([1.0, 0, 0, 0])
