"""The pose targets a network regresses (posereg.targets): encode and decode by hand and round trip."""

import numpy as np
import pytest

from posereg import geometry as g
from posereg.targets import PoseTarget


def sweep_through_180(n=50):
    """A probe turned 170..190 degrees about x: across the +-180 cut of both qw >= 0 and the Euler angles."""
    angles = np.column_stack([np.linspace(170, 190, n), np.zeros(n), np.full(n, 5.0)])
    return g.quat_from_euler_xyz_deg(angles)


@pytest.mark.parametrize("kind", ["quaternion", "euler_xyz_deg"])
def test_encode_is_continuous_across_the_cut_and_decodes_to_the_same_rotations(kind):
    q = sweep_through_180()
    target = PoseTarget.fit(kind, q)
    encoded = target.encode_rotation(q)
    step = np.abs(np.diff(encoded, axis=0)).max()
    assert step < (0.01 if kind == "quaternion" else 0.5), step  # 20 deg over 49 steps: 0.41 deg or 0.0036 a step
    np.testing.assert_allclose(g.rotation_error_deg(target.decode_rotation(encoded), q), 0, atol=1e-5)
    back = PoseTarget.from_dict(target.to_dict())
    assert back == target


def test_the_euler_target_by_hand():
    """Angles of the turn away from the training mean: a probe at pitch -90 deg (the forearm's pose in the
    tracker frame, the xyz singularity) turned 2 deg about x of its own mean pose encodes as (2, 0, 0)."""
    at_lock = g.quat_from_euler_xyz_deg(np.array([[0.0, -90.0, 0.0]]))
    turns = g.quat_from_euler_xyz_deg(np.array([[2.0, 0, 0], [-2.0, 0, 0], [0, 0, 3.0], [0, 0, -3.0]]))
    q = g.quat_multiply(at_lock, turns)
    target = PoseTarget.fit("euler_xyz_deg", q)
    np.testing.assert_allclose(g.rotation_error_deg(np.array(target.reference)[None], at_lock), 0, atol=1e-6)
    np.testing.assert_allclose(target.encode_rotation(q), [[2, 0, 0, 0], [-2, 0, 0, 0], [0, 0, 3, 0], [0, 0, -3, 0]],
                               atol=1e-6)
    assert target.element_mask() == [1.0] * 6 + [0.0] and target.start().tolist() == [0.0] * 4


def test_a_checkpoint_without_a_target_regressed_the_quaternion():
    target = PoseTarget.from_dict(None)
    assert target.kind == "quaternion" and target.element_mask() == [1.0] * 7
    np.testing.assert_allclose(target.decode_rotation(np.array([[-2.0, 0, 0, 0]])), [[1.0, 0, 0, 0]])
