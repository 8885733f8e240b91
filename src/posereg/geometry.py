"""Pose convention and rotation maths, in one place.

Our pose (DESIGN.md, Conventions): the camera centre ``C`` in the world frame and the unit
quaternion ``q = (qw, qx, qy, qz)`` that rotates camera-frame vectors into the world frame
(``R_wc``), with ``qw >= 0``. Camera axes follow OpenCV/COLMAP: x right, y down, z forward.
COLMAP stores the inverse, world-to-camera ``x_cam = R_cw @ x_world + t_cw``;
:func:`pose_from_world_to_camera` and :func:`world_to_camera_from_pose` convert between them.
"""

from __future__ import annotations

import numpy as np


def normalize_quat(q: np.ndarray) -> np.ndarray:
    """Unit quaternions (..., 4) in (w, x, y, z) order with ``w >= 0``."""
    q = np.asarray(q, dtype=np.float64)
    norm = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(~np.isfinite(norm)) or np.any(norm < 1e-12):
        raise ValueError("quaternion with zero or non-finite norm")
    q = q / norm
    return np.where(q[..., :1] < 0, -q, q)



def align_hemisphere(quats: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Each quaternion of (n, 4) signed to lie within 90 degrees (in S^3) of ``reference``: q * sign(<q, ref>).

    q and -q are one rotation; the stored convention (qw >= 0) cuts S^3 at qw = 0, so rotations near
    180 degrees from the identity flip sign between neighbouring frames. Signed towards the data's own
    mean instead, a set of rotations spread less than 180 degrees about it is continuous.
    """
    q = np.asarray(quats, dtype=np.float64)
    return q * np.where(q @ np.asarray(reference, dtype=np.float64) < 0, -1.0, 1.0)[:, None]

def quat_to_rotmat(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of quaternions (..., 4) in (w, x, y, z) order."""
    w, x, y, z = np.moveaxis(normalize_quat(q), -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        -2,
    )


def rotmat_to_quat(R: np.ndarray) -> np.ndarray:
    """Quaternions (..., 4), (w, x, y, z) with ``w >= 0``, of rotation matrices (..., 3, 3).

    Shepperd's method: pick the largest of the four squared components to divide by, so
    the result is accurate for every rotation, 180 degrees included.
    """
    R = np.asarray(R, dtype=np.float64)
    m = R.reshape(-1, 3, 3)
    tr = np.trace(m, axis1=1, axis2=2)
    diag = np.stack([tr, m[:, 0, 0], m[:, 1, 1], m[:, 2, 2]], axis=1)
    pick = np.argmax(diag, axis=1)
    q = np.empty((len(m), 4))
    for i, (k, r) in enumerate(zip(pick, m)):
        if k == 0:
            s = 2.0 * np.sqrt(1.0 + tr[i])
            q[i] = [s / 4, (r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s]
        elif k == 1:
            s = 2.0 * np.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
            q[i] = [(r[2, 1] - r[1, 2]) / s, s / 4, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s]
        elif k == 2:
            s = 2.0 * np.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
            q[i] = [(r[0, 2] - r[2, 0]) / s, (r[0, 1] + r[1, 0]) / s, s / 4, (r[1, 2] + r[2, 1]) / s]
        else:
            s = 2.0 * np.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
            q[i] = [(r[1, 0] - r[0, 1]) / s, (r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, s / 4]
    return normalize_quat(q).reshape(R.shape[:-2] + (4,))


def euler_xyz_deg(q: np.ndarray) -> np.ndarray:
    """Extrinsic x-y-z Euler angles (deg) of (w, x, y, z) quaternions: R = Rz(c) Ry(b) Rx(a) -> (a, b, c).

    scipy's ``Rotation.as_euler("xyz")`` convention (tests/test_geometry.py compares); at gimbal lock
    (b = +-90 deg) the third angle is set to zero, as scipy does.
    """
    R = quat_to_rotmat(q).reshape(-1, 3, 3)
    b = np.arcsin(np.clip(-R[:, 2, 0], -1.0, 1.0))
    locked = np.abs(R[:, 2, 0]) > 1.0 - 1e-12
    a = np.where(locked, np.arctan2(-R[:, 1, 2], R[:, 1, 1]), np.arctan2(R[:, 2, 1], R[:, 2, 2]))
    c = np.where(locked, 0.0, np.arctan2(R[:, 1, 0], R[:, 0, 0]))
    return np.degrees(np.stack([a, b, c], axis=-1))


def quat_from_euler_xyz_deg(angles: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z; ``qw >= 0``) of extrinsic x-y-z Euler angles (deg), the inverse of
    :func:`euler_xyz_deg`: R = Rz(c) Ry(b) Rx(a), so q = q_z(c) q_y(b) q_x(a)."""
    half = np.radians(np.asarray(angles, dtype=np.float64)) / 2
    c, s = np.cos(half), np.sin(half)
    zero = np.zeros_like(c[..., 0])
    qx = np.stack([c[..., 0], s[..., 0], zero, zero], -1)
    qy = np.stack([c[..., 1], zero, s[..., 1], zero], -1)
    qz = np.stack([c[..., 2], zero, zero, s[..., 2]], -1)
    return normalize_quat(quat_multiply(quat_multiply(qz, qy), qx))


def quat_conjugate(q: np.ndarray) -> np.ndarray:
    """The conjugate (w, -x, -y, -z): the inverse rotation of a unit quaternion."""
    return np.asarray(q, dtype=np.float64) * np.array([1.0, -1.0, -1.0, -1.0])


def wrap_deg(angles: np.ndarray, centre: np.ndarray | float = 0.0) -> np.ndarray:
    """Angles (deg) shifted by whole turns into [centre - 180, centre + 180)."""
    centre = np.asarray(centre, dtype=np.float64)
    return (np.asarray(angles, dtype=np.float64) - centre + 180.0) % 360.0 - 180.0 + centre


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of (w, x, y, z) quaternions; the rotation ``R(a) @ R(b)``."""
    aw, ax, ay, az = np.moveaxis(np.asarray(a, dtype=np.float64), -1, 0)
    bw, bx, by, bz = np.moveaxis(np.asarray(b, dtype=np.float64), -1, 0)
    return np.stack(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ],
        -1,
    )


def pose_from_world_to_camera(R_cw: np.ndarray, t_cw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Our pose ``(C, q_wc)`` from COLMAP's world-to-camera ``(R_cw, t_cw)``."""
    R_cw = np.asarray(R_cw, dtype=np.float64)
    t_cw = np.asarray(t_cw, dtype=np.float64)
    R_wc = np.swapaxes(R_cw, -1, -2)
    centre = -np.einsum("...ij,...j->...i", R_wc, t_cw)
    return centre, rotmat_to_quat(R_wc)


def world_to_camera_from_pose(centre: np.ndarray, q_wc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """COLMAP's world-to-camera ``(R_cw, t_cw)`` from our pose ``(C, q_wc)``."""
    R_cw = np.swapaxes(quat_to_rotmat(q_wc), -1, -2)
    t_cw = -np.einsum("...ij,...j->...i", R_cw, np.asarray(centre, dtype=np.float64))
    return R_cw, t_cw


def project(K: np.ndarray, centre: np.ndarray, q_wc: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Pixel coordinates (N, 2) of world points (N, 3) seen by a pinhole camera at our pose."""
    R_cw, t_cw = world_to_camera_from_pose(centre, q_wc)
    cam = np.asarray(points, dtype=np.float64) @ R_cw.T + t_cw
    uvw = cam @ np.asarray(K, dtype=np.float64).T
    return uvw[:, :2] / uvw[:, 2:3]


def rotation_error_deg(q_pred: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """Geodesic angle ``2 acos(|<q_pred, q_ref>|)`` in degrees, after normalising both."""
    dot = np.abs(np.sum(normalize_quat(q_pred) * normalize_quat(q_ref), axis=-1))
    return np.degrees(2.0 * np.arccos(np.clip(dot, 0.0, 1.0)))


def axis_angle_quat(axis: np.ndarray, angle_rad: float) -> np.ndarray:
    """The (w, x, y, z) quaternion of a rotation by ``angle_rad`` about ``axis``."""
    axis = np.asarray(axis, dtype=np.float64)
    axis = axis / np.linalg.norm(axis)
    return normalize_quat(np.concatenate([[np.cos(angle_rad / 2)], np.sin(angle_rad / 2) * axis]))


def look_at_rotation(forward: np.ndarray, up_hint: np.ndarray = (0.0, 0.0, 1.0)) -> np.ndarray:
    """``R_wc`` of a camera looking along ``forward`` (world), image y-axis pointing away from ``up_hint``."""
    z = np.asarray(forward, dtype=np.float64)
    z = z / np.linalg.norm(z)
    x = np.cross(z, np.asarray(up_hint, dtype=np.float64))
    x = x / np.linalg.norm(x)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=1)


def sphere_direction(az_deg: np.ndarray, el_deg: np.ndarray) -> np.ndarray:
    """Unit vectors (N, 3) at azimuth and elevation (degrees), the inverse of :func:`azimuth_elevation`:
    ``(cos el cos az, cos el sin az, sin el)``."""
    az, el = np.radians(az_deg), np.radians(el_deg)
    return np.column_stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)])


def azimuth_elevation(centres: np.ndarray, target=(0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray]:
    """Azimuth in [0, 360) and elevation in [-90, 90] (degrees) of camera centres (N, 3) seen
    from ``target``: azimuth anticlockwise about +z from +x, elevation above the xy-plane
    (the convention of :func:`render_turntable`). Straight above or below, azimuth is 0."""
    v = np.atleast_2d(np.asarray(centres, dtype=np.float64)) - np.asarray(target, dtype=np.float64)
    az = np.degrees(np.arctan2(v[:, 1], v[:, 0])) % 360.0
    az = np.where(az >= 360.0, 0.0, az)  # -1e-17 % 360 rounds to 360
    el = np.degrees(np.arctan2(v[:, 2], np.hypot(v[:, 0], v[:, 1])))
    return az, el
