"""The pose targets a network regresses (posereg.targets): encode and decode by hand and round trip."""

import numpy as np
import pytest

from posereg import geometry as g
from posereg.errors import PoseregError
from posereg.poses import PoseStats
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
    assert target.element_mask().tolist() == [1.0] * 6 + [0.0]
    encoded = np.column_stack([np.ones((4, 3)), target.encode_rotation(q)])
    np.testing.assert_allclose(target.start(encoded), [1, 1, 1, 0, 0, 0, 0], atol=1e-6)  # the mean turn is none


def test_a_checkpoint_without_a_target_regressed_the_quaternion():
    target = PoseTarget.from_dict(None)
    assert target.kind == "quaternion" and target.element_mask().tolist() == [1.0] * 7
    np.testing.assert_allclose(target.decode_rotation(np.array([[-2.0, 0, 0, 0]])), [[1.0, 0, 0, 0]])


def _orbit(az_deg, el_deg, point=(0.1, -0.2, 0.05), radius=0.6):
    """Cameras on a sphere about ``point`` looking at it, image up towards +z (the turntable's layout)."""
    az, el = np.radians(az_deg), np.radians(el_deg)
    centres = np.asarray(point) + radius * np.column_stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])
    quats = g.rotmat_to_quat(np.stack([g.look_at_rotation(np.asarray(point) - c) for c in centres]))
    return centres, quats


def test_the_orbit_target_by_hand():
    """The PoseCap thesis's small-NORB target: azimuth and elevation in degrees about the point the cameras look at."""
    az, el = np.array([0.0, 20.0, 90.0, 200.0, 340.0]), np.array([30.0, 45.0, 70.0, 35.0, 60.0])
    centres, quats = _orbit(az, el)
    stats = PoseStats([0.1, 0.0, 0.2], [0.5, 0.25, 2.0], [False] * 3, "m")
    target = PoseTarget.fit("azimuth_elevation_deg", quats, stats.standardize(centres), stats)
    np.testing.assert_allclose(target.orbit, [0.1, -0.2, 0.05, 0.6], atol=1e-9)
    encoded = target.encode(stats.standardize(centres), quats, stats)
    np.testing.assert_allclose(encoded[:, :2], np.column_stack([az, el]), atol=1e-9)
    assert (encoded[:, 2:] == 0).all() and target.element_mask().tolist() == [1, 1, 0, 0, 0, 0, 0]
    np.testing.assert_allclose(target.start(encoded)[:2], [az.mean(), el.mean()])
    pos, q = target.decode(encoded, stats)
    np.testing.assert_allclose(pos, centres, atol=1e-9)
    np.testing.assert_allclose(g.rotation_error_deg(q, quats), 0, atol=1e-5)
    assert PoseTarget.from_dict(target.to_dict()) == target
    # an azimuth 360 deg on is the same camera
    np.testing.assert_allclose(target.decode(encoded + [360, 0, 0, 0, 0, 0, 0], stats)[0], centres, atol=1e-9)


def test_the_orbit_target_refuses_cameras_that_look_one_way():
    centres = np.column_stack([np.arange(5.0), np.zeros(5), np.zeros(5)])  # a dolly shot: every axis parallel
    with pytest.raises(PoseregError, match="optical axes are"):
        PoseTarget.fit("azimuth_elevation_deg", np.tile([1.0, 0, 0, 0], (5, 1)), centres,
                       PoseStats([0.0] * 3, [1.0] * 3, [False] * 3, "m"))


def test_a_noise_level_position_axis_is_left_out_and_predicted_at_the_mean():
    stats = PoseStats([4.0, 3.0, 0.4], [1.4, 1.0, 1.0], [False, False, True], "m")
    target = PoseTarget.fit("quaternion", np.array([[1.0, 0, 0, 0]]))
    assert target.element_mask(stats).tolist() == [1, 1, 0, 1, 1, 1, 1]
    assert target.element_mask().tolist() == [1.0] * 7
    raw = np.array([[1.0, -1.0, 0.3, 1, 0, 0, 0]])
    centres, quats = target.decode(raw, stats)
    np.testing.assert_allclose(centres, [[5.4, 2.0, 0.4]])  # z: whatever the network says, the mean
    np.testing.assert_allclose(quats, [[1, 0, 0, 0]])


def test_each_outputs_spread_is_its_std_and_one_where_nothing_is_counted_or_varies():
    target = PoseTarget.fit("euler_xyz_deg", np.array([[1.0, 0, 0, 0]] * 2))
    train = np.array([[0.0, 5.0, 1.0, 1.0, 0.0, 2.0, 9.0], [2.0, 5.0, 3.0, 3.0, 0.0, 6.0, -9.0]])
    stats = PoseStats([0.0] * 3, [1.0] * 3, [False, False, True], "m")
    # x: std 1; y: no spread; z: flagged; Euler angles: 1, none, 2; the seventh output is idle
    np.testing.assert_allclose(target.spread(train, stats), [1.0, 1.0, 1.0, 1.0, 1.0, 2.0, 1.0])
