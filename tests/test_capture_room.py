"""The synthetic room: determinism, geometry of depth and poses, trajectories, SIFT-friendliness."""

import math

import cv2
import numpy as np
import pytest

from posereg.capture.room import TRAJECTORIES, camera_path, intersect, render_room, room_scene
from posereg.errors import PoseregError
from posereg.geometry import project, quat_to_rotmat, rotation_error_deg

SMALL = {"frames": 5, "width": 64, "height": 48, "fov_deg": 70.0}


@pytest.fixture(scope="module")
def small():
    return render_room(**SMALL, trajectory="handheld", seed=3)


@pytest.fixture(scope="module", params=TRAJECTORIES)
def qvga(request):
    """(trajectory, capture): four frames at the default size, where SIFT is checked."""
    return request.param, render_room(4, 320, 240, request.param, seed=0, fov_deg=70.0)


def _back_project(cap, i, uv):
    """World points (N, 3) seen at image points ``uv`` (N, 2) of frame ``i``, by the depth there."""
    height, width = cap.depths_mm[i].shape
    cols = np.clip(np.floor(uv[:, 0]).astype(int), 0, width - 1)
    rows = np.clip(np.floor(uv[:, 1]).astype(int), 0, height - 1)
    z = cap.depths_mm[i][rows, cols].astype(np.float64) / 1000.0
    cam = (np.column_stack([uv, np.ones(len(uv))]) @ np.linalg.inv(cap.K).T) * z[:, None]
    return cam @ quat_to_rotmat(cap.quats[i]).T + cap.centres[i]


def _on_surface(scene, points, tol=2e-3):
    """Whether each point lies on a wall, the floor, the ceiling or a box face."""
    inside_room = np.all((points > -tol) & (points < scene.size + tol), axis=1)
    on_room = np.min(np.minimum(np.abs(points), np.abs(points - scene.size)), axis=1) < tol
    on_box = np.zeros(len(points), bool)
    for lo, hi in zip(scene.box_lo, scene.box_hi):
        inside = np.all((points > lo - tol) & (points < hi + tol), axis=1)
        on_plane = np.min(np.minimum(np.abs(points - lo), np.abs(points - hi)), axis=1) < tol
        on_box |= inside & on_plane
    return inside_room & (on_room | on_box)


def test_capture_types_and_intrinsics(small):
    assert len(small.images) == len(small.depths_mm) == 5
    for image, depth in zip(small.images, small.depths_mm):
        assert image.shape == (48, 64, 3) and image.dtype == np.uint8
        assert depth.shape == (48, 64) and depth.dtype == np.float32
    assert small.centres.shape == (5, 3) and small.quats.shape == (5, 4)
    np.testing.assert_allclose(np.linalg.norm(small.quats, axis=1), 1.0)
    assert np.all(small.quats[:, 0] >= 0)
    f = 32 / math.tan(math.radians(35))  # 70 degrees across 64 pixels
    np.testing.assert_allclose(small.K, [[f, 0, 32], [0, f, 24], [0, 0, 1]])


def test_same_seed_same_bytes_other_seed_other_images(small):
    again = render_room(**SMALL, trajectory="handheld", seed=3)
    assert all(a.tobytes() == b.tobytes() for a, b in zip(small.images, again.images))
    assert all(a.tobytes() == b.tobytes() for a, b in zip(small.depths_mm, again.depths_mm))
    assert small.centres.tobytes() == again.centres.tobytes()
    assert small.quats.tobytes() == again.quats.tobytes()
    other = render_room(**SMALL, trajectory="handheld", seed=4)
    for a, b in zip(small.images, other.images):
        assert np.mean(np.abs(a.astype(int) - b.astype(int))) > 10


def test_images_are_textured_not_flat(small):
    for image in small.images:
        assert image.std() > 20
        colours, counts = np.unique(image.reshape(-1, 3) // 16, axis=0, return_counts=True)
        assert len(colours) > 50 and counts.max() < 0.2 * counts.sum()


def test_depth_back_projects_onto_the_scene_and_projects_back(small):
    scene = room_scene(3)
    rows, cols = np.mgrid[0:48, 0:64]
    centres = np.column_stack([cols.ravel(), rows.ravel()]) + 0.5  # pixel (0, 0) is centred on (0.5, 0.5)
    for i in range(len(small.images)):
        points = _back_project(small, i, centres)
        assert np.all(_on_surface(scene, points))
        uv = project(small.K, small.centres[i], small.quats[i], points)
        np.testing.assert_allclose(uv, centres, atol=1e-6)


def _brute_force(scene, origin, d):
    """First hit (t, face) of one ray, trying every face plane of the room and the boxes."""
    best = (np.inf, -1)
    boxes = [(np.zeros(3), scene.size)] + list(zip(scene.box_lo, scene.box_hi))
    for b, (lo, hi) in enumerate(boxes):
        for axis in range(3):
            for side, plane in enumerate((lo[axis], hi[axis])):
                if d[axis] == 0:
                    continue
                t = (plane - origin[axis]) / d[axis]
                p = origin + t * d
                others = [a for a in range(3) if a != axis]
                if t > 1e-12 and t < best[0] and np.all((p[others] >= lo[others]) & (p[others] <= hi[others])):
                    best = (t, 6 * b + 2 * axis + side)
    return best


def test_intersect_matches_brute_force():
    scene = room_scene(5)
    rng = np.random.default_rng(0)
    origin = np.array([4.0, 3.0, 1.2])
    dirs = rng.standard_normal((300, 3))
    dirs[:20, 2] = 0.0  # horizontal rays: a zero component must not confuse the slab test
    t, face = intersect(scene, origin, dirs)
    for i, d in enumerate(dirs):
        t_ref, face_ref = _brute_force(scene, origin, d)
        assert t[i] == pytest.approx(t_ref, rel=1e-9)
        assert face[i] == face_ref
    assert np.any(face >= 6)  # some rays do hit furniture


def test_intersect_known_rays():
    scene = room_scene(0)
    origin = np.array([4.0, 3.0, 1.5])
    t, face = intersect(scene, origin, np.array([[0, 0, 1.0], [0, 0, -2.0], [1.0, 0, 0.8]]))
    np.testing.assert_allclose(t[:2], [1.5, 0.75])  # the ceiling, the floor (dirs not unit)
    assert list(face[:2]) == [5, 4]
    np.testing.assert_allclose(origin + t[2] * np.array([1.0, 0, 0.8]), [5.875, 3.0, 3.0])
    assert face[2] == 5


@pytest.mark.parametrize("seed", [0, 7])
def test_robot_is_planar_and_yaw_only(seed):
    centres, quats = camera_path("robot", 80, seed)
    assert np.all(centres[:, 2] == centres[0, 2])
    R = quat_to_rotmat(quats)
    np.testing.assert_allclose(R[:, :, 1], np.tile([0.0, 0.0, -1.0], (80, 1)), atol=1e-12)  # no roll or pitch
    assert np.sum(np.linalg.norm(np.diff(centres, axis=0), axis=1)) > 5.0
    assert np.max(rotation_error_deg(quats, quats[:1])) > 90
    assert np.all(rotation_error_deg(quats[1:], quats[:-1]) < 8)


def test_rendered_poses_are_the_trajectory(small, qvga):
    for trajectory, cap, seed in (("handheld", small, 3), qvga + (0,)):
        centres, quats = camera_path(trajectory, len(cap.images), seed)
        np.testing.assert_array_equal(cap.centres, centres)
        np.testing.assert_array_equal(cap.quats, quats)
        for depth in cap.depths_mm:
            assert np.median(depth) > 1000  # looking at surfaces a sensible distance away


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_handheld_moves_turns_and_stays_clear(seed):
    centres, quats = camera_path("handheld", 80, seed)
    R = quat_to_rotmat(quats)
    assert np.ptp(centres[:, :2], axis=0).max() > 2.0
    assert np.ptp(centres[:, 2]) > 0.1
    assert np.max(rotation_error_deg(quats, quats[:1])) > 90
    pitch = np.degrees(np.arcsin(R[:, 2, 2]))  # elevation of the optical axis
    roll = np.degrees(np.arcsin(R[:, 2, 0]))  # tilt of the image x-axis out of the horizontal
    assert 5 < np.ptp(pitch) and np.abs(pitch).max() < 20
    assert 5 < np.ptp(roll) and np.abs(roll).max() < 20
    # SfM-friendly: every step turns a little and moves enough for parallax.
    step_deg = rotation_error_deg(quats[1:], quats[:-1])
    step_m = np.linalg.norm(np.diff(centres, axis=0), axis=1)
    assert np.all(step_deg < 8) and np.all(step_m > 0.03) and np.all(step_m < 0.2)
    scene = room_scene(seed)
    assert np.all((centres[:, :2] > 1.0) & (centres[:, :2] < scene.size[:2] - 1.0))
    for lo, hi in zip(scene.box_lo, scene.box_hi):
        gap = np.maximum(np.maximum(lo[:2] - centres[:, :2], centres[:, :2] - hi[:2]), 0)
        assert np.all(np.linalg.norm(gap, axis=1) > 0.5)


def test_sift_finds_and_matches_features(qvga):
    _, cap = qvga
    sift, matcher = cv2.SIFT_create(), cv2.BFMatcher()
    features = [sift.detectAndCompute(cv2.cvtColor(im, cv2.COLOR_RGB2GRAY), None) for im in cap.images]
    for keypoints, _ in features:
        assert len(keypoints) > 300
    for i in range(len(features) - 1):
        (kp_a, des_a), (kp_b, des_b) = features[i], features[i + 1]
        good = [m for m, n in matcher.knnMatch(des_a, des_b, k=2) if m.distance < 0.75 * n.distance]
        assert len(good) > 100
        # The matches agree with the ground truth: depth and pose carry frame i onto frame i + 1.
        # OpenCV puts pixel centres on integers, our K half a pixel further on.
        xy_a = np.array([kp_a[m.queryIdx].pt for m in good])
        xy_b = np.array([kp_b[m.trainIdx].pt for m in good]) + 0.5
        points = _back_project(cap, i, xy_a + 0.5)
        predicted = project(cap.K, cap.centres[i + 1], cap.quats[i + 1], points)
        assert np.mean(np.linalg.norm(predicted - xy_b, axis=1) < 2.0) > 0.8


@pytest.mark.parametrize(
    ("kwargs", "key"),
    [
        ({"trajectory": "spiral"}, "capture.room.trajectory"),
        ({"frames": 0}, "capture.room.frames"),
        ({"frames": 1}, "capture.room.frames"),
        ({"frames": 2.5}, "capture.room.frames"),
        ({"frames": True}, "capture.room.frames"),
        ({"width": 0}, "capture.room.width"),
        ({"height": "48"}, "capture.room.height"),
        ({"fov_deg": 0.0}, "capture.room.fov_deg"),
        ({"seed": -1}, "capture.seed"),
    ],
)
def test_bad_params_raise(kwargs, key):
    args = {**SMALL, "trajectory": "handheld", "seed": 0, **kwargs}
    with pytest.raises(PoseregError, match=key) as err:
        render_room(**args)
    assert "\n" not in str(err.value)
