"""The pose convention against COLMAP's own, and rotation maths against independent formulas."""

import numpy as np
import pycolmap
import pytest

from posereg import geometry as g


def random_quats(n, seed=0):
    q = np.random.default_rng(seed).normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_quat_to_rotmat_matches_pycolmap():
    for q in random_quats(20):
        # pycolmap orders quaternions (x, y, z, w)
        R_ref = pycolmap.Rotation3d(np.r_[q[1:], q[0]]).matrix()
        np.testing.assert_allclose(g.quat_to_rotmat(q), R_ref, atol=1e-12)


def test_rotmat_to_quat_round_trip_with_positive_w():
    qs = g.normalize_quat(random_quats(200, 1))
    back = g.rotmat_to_quat(g.quat_to_rotmat(qs))
    np.testing.assert_allclose(back, qs, atol=1e-12)
    assert np.all(back[:, 0] >= 0)
    # 180-degree rotations, where the trace-based formula alone breaks down
    for axis in np.eye(3):
        R = g.quat_to_rotmat(g.axis_angle_quat(axis, np.pi))
        np.testing.assert_allclose(g.quat_to_rotmat(g.rotmat_to_quat(R)), R, atol=1e-12)


def test_pose_from_colmap_world_to_camera():
    rng = np.random.default_rng(2)
    for q in random_quats(10, 3):
        t = rng.normal(size=3)
        cam_from_world = pycolmap.Rigid3d(pycolmap.Rotation3d(np.r_[q[1:], q[0]]), t)
        world_from_cam = cam_from_world.inverse()
        centre, q_wc = g.pose_from_world_to_camera(cam_from_world.rotation.matrix(), t)
        np.testing.assert_allclose(centre, world_from_cam.translation, atol=1e-12)
        np.testing.assert_allclose(g.quat_to_rotmat(q_wc), world_from_cam.rotation.matrix(), atol=1e-12)


def test_world_to_camera_from_pose_inverts_and_agrees_with_colmap_projection():
    rng = np.random.default_rng(4)
    centre = rng.normal(size=3)
    q_wc = g.normalize_quat(random_quats(1, 5)[0])
    R_cw, t_cw = g.world_to_camera_from_pose(centre, q_wc)
    c2, q2 = g.pose_from_world_to_camera(R_cw, t_cw)
    np.testing.assert_allclose(c2, centre, atol=1e-12)
    np.testing.assert_allclose(q2, q_wc, atol=1e-12)
    # A point in front of the camera projects where COLMAP's camera model puts it.
    cam = pycolmap.Camera(model="PINHOLE", width=64, height=48, params=[50.0, 52.0, 32.0, 24.0])
    point_cam = np.array([0.3, -0.2, 2.0])
    point_world = g.quat_to_rotmat(q_wc) @ point_cam + centre
    K = np.array([[50.0, 0, 32.0], [0, 52.0, 24.0], [0, 0, 1]])
    uv = g.project(K, centre, q_wc, point_world[None])[0]
    cam_from_world = pycolmap.Rigid3d(pycolmap.Rotation3d(R_cw), t_cw)
    np.testing.assert_allclose(uv, cam.img_from_cam(cam_from_world * point_world), atol=1e-9)


def test_camera_axes_follow_opencv():
    # Looking along world +x with z up: image x points to world -y (right), image y to world -z (down).
    R = g.look_at_rotation([1.0, 0.0, 0.0])
    np.testing.assert_allclose(R[:, 0], [0, -1, 0], atol=1e-12)
    np.testing.assert_allclose(R[:, 1], [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(R[:, 2], [1, 0, 0], atol=1e-12)


def test_rotation_error_matches_trace_formula():
    qa, qb = random_quats(100, 6), random_quats(100, 7)
    Ra, Rb = g.quat_to_rotmat(qa), g.quat_to_rotmat(qb)
    cos = (np.trace(np.swapaxes(Ra, 1, 2) @ Rb, axis1=1, axis2=2) - 1) / 2
    np.testing.assert_allclose(g.rotation_error_deg(qa, qb), np.degrees(np.arccos(np.clip(cos, -1, 1))), atol=1e-6)


def test_rotation_error_hand_cases():
    ident = np.array([1.0, 0, 0, 0])
    assert g.rotation_error_deg(ident, g.axis_angle_quat([0, 0, 1], np.radians(90))) == pytest.approx(90)
    # q and -q are the same rotation, and the error ignores the scale of either input
    q = g.axis_angle_quat([1, 1, 0], 0.7)
    assert g.rotation_error_deg(-3 * q, q) == pytest.approx(0, abs=1e-6)
    assert g.rotation_error_deg(ident, g.axis_angle_quat([0, 1, 0], np.radians(180))) == pytest.approx(180)


def test_quat_multiply_composes_rotations():
    a, b = random_quats(2, 8)
    np.testing.assert_allclose(g.quat_to_rotmat(g.quat_multiply(a, b)), g.quat_to_rotmat(a) @ g.quat_to_rotmat(b), atol=1e-12)


def test_normalize_refuses_zero_quaternion():
    with pytest.raises(ValueError):
        g.normalize_quat([0.0, 0.0, 0.0, 0.0])


def test_align_hemisphere_signs_towards_the_reference_and_keeps_rotations():
    # rotations about x near 180 degrees: qw = cos(theta / 2) changes sign at theta = 180, so the stored
    # convention (qw >= 0) flips qx between neighbours; aligned to their mean they are continuous.
    theta = np.radians(np.linspace(160, 200, 9))
    stored = g.normalize_quat(np.stack([np.cos(theta / 2), np.sin(theta / 2), 0 * theta, 0 * theta], axis=1))
    assert np.ptp(stored[:, 1]) > 1.9  # +1 and -1 side by side
    aligned = g.align_hemisphere(stored, np.array([0.0, 1.0, 0.0, 0.0]))
    assert np.all(aligned[:, 1] > 0.98) and np.all(np.diff(aligned[:, 0]) < 0)  # continuous in theta
    assert np.allclose(g.rotation_error_deg(aligned, stored), 0.0, atol=1e-6)  # the same rotations
    assert np.array_equal(g.align_hemisphere(aligned, np.array([0.0, 1.0, 0.0, 0.0])), aligned)


def test_euler_xyz_matches_scipy_including_gimbal_lock():
    from scipy.spatial.transform import Rotation

    rots = Rotation.random(200, random_state=3)
    q = rots.as_quat()[:, [3, 0, 1, 2]]  # scipy (x, y, z, w) -> ours (w, x, y, z)
    np.testing.assert_allclose(g.euler_xyz_deg(q), rots.as_euler("xyz", degrees=True), atol=1e-8)
    # hand case: 30 deg about x alone, and the two gimbal locks (b = +-90: the third angle is zero)
    assert g.euler_xyz_deg(np.array([[np.cos(np.pi / 12), np.sin(np.pi / 12), 0, 0]]))[0] == pytest.approx([30, 0, 0])
    for b in (90.0, -90.0):
        locked = Rotation.from_euler("xyz", [40.0, b, 0.0], degrees=True)
        with pytest.warns(UserWarning):
            expected = locked.as_euler("xyz", degrees=True)
        got = g.euler_xyz_deg(locked.as_quat()[None, [3, 0, 1, 2]])[0]
        np.testing.assert_allclose(got, expected, atol=1e-6)
        np.testing.assert_allclose(got, [40.0, b, 0.0], atol=1e-6)


def test_quat_from_euler_xyz_matches_scipy_and_inverts_euler_xyz():
    from scipy.spatial.transform import Rotation

    angles = np.random.default_rng(5).uniform([-180, -89, -180], [180, 89, 180], size=(200, 3))
    expected = Rotation.from_euler("xyz", angles, degrees=True).as_quat()[:, [3, 0, 1, 2]]
    got = g.quat_from_euler_xyz_deg(angles)
    assert np.all(got[:, 0] >= 0)
    np.testing.assert_allclose(g.rotation_error_deg(got, expected), 0, atol=1e-5)
    np.testing.assert_allclose(g.euler_xyz_deg(got), angles, atol=1e-8)
    # hand case: 90 deg about z alone is (cos 45, 0, 0, sin 45)
    np.testing.assert_allclose(g.quat_from_euler_xyz_deg(np.array([[0.0, 0.0, 90.0]]))[0],
                               [2**-0.5, 0, 0, 2**-0.5], atol=1e-12)


def test_wrap_deg_by_hand():
    np.testing.assert_allclose(g.wrap_deg(np.array([190.0, -190.0, 179.0, 540.0])), [-170.0, 170.0, 179.0, -180.0])
    np.testing.assert_allclose(g.wrap_deg(np.array([-179.0, 179.0]), 170.0), [181.0, 179.0])


def test_quat_conjugate_inverts_the_rotation():
    q = random_quats(5, seed=4)
    np.testing.assert_allclose(g.quat_multiply(q, g.quat_conjugate(q)), np.tile([1.0, 0, 0, 0], (5, 1)), atol=1e-12)


def test_sphere_direction_is_the_inverse_of_azimuth_elevation():
    from posereg.geometry import azimuth_elevation, sphere_direction

    az, el = np.array([0.0, 90.0, 200.0, 340.0]), np.array([30.0, 0.0, -45.0, 70.0])
    v = sphere_direction(az, el)
    np.testing.assert_allclose(v[1], [0, 1, 0], atol=1e-12)  # azimuth 90 on the horizon: +y
    np.testing.assert_allclose(np.linalg.norm(v, axis=1), 1.0)
    back_az, back_el = azimuth_elevation(v)
    np.testing.assert_allclose(back_az, az, atol=1e-9)
    np.testing.assert_allclose(back_el, el, atol=1e-9)
