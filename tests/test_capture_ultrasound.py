"""The synthetic ultrasound source: screens, crop box, B-mode physics, preset motion, tracker noise."""

import math

import numpy as np
import pytest

from posereg.capture import ultrasound as us
from posereg.capture.ultrasound import (
    CROP_BOX, FOV_CM, PIXEL_CM, PRESETS, TRACKER_OFFSET_CM, probe_path, probe_states, render_ultrasound,
    tracker_readings,
)
from posereg.errors import PoseregError
from posereg.geometry import quat_to_rotmat, rotation_error_deg

FRAMES = 5
X0, Y0, W, H = CROP_BOX


@pytest.fixture(scope="module")
def captures():
    return {preset: render_ultrasound(preset, FRAMES, seed=3, noise_mm=1.0, passes=1) for preset in PRESETS}


def _crop(image):
    return image[Y0:Y0 + H, X0:X0 + W]


def _tissue_pose(preset, frames, seed):
    """True probe poses in the tissue frame: centres (N, 3) cm and rotations (N, 3, 3)."""
    centres, quats = probe_path(preset, frames, seed, 1)
    return centres - np.array(TRACKER_OFFSET_CM[us.PRESET_SETTINGS[preset]["tissue"]]), quat_to_rotmat(quats)


def _relative_rotvec_deg(preset, R):
    """Rotation vectors (N, 3), degrees, of the probe relative to its preset's base orientation,
    in the probe frame: components about lateral x (fan), axial y (yaw), normal z (rock)."""
    rel = np.einsum("ij,nik->njk", us._BASE[us.PRESET_SETTINGS[preset]["tissue"]], R)
    angle = np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1))
    axis = np.stack([rel[:, 2, 1] - rel[:, 1, 2], rel[:, 0, 2] - rel[:, 2, 0], rel[:, 1, 0] - rel[:, 0, 1]], 1)
    scale = np.where(angle > 1e-9, angle / np.maximum(2 * np.sin(angle), 1e-12), 0.5)
    return np.degrees(axis * scale[:, None])


def test_capture_layout(captures):
    for preset, cap in captures.items():
        assert len(cap.images) == FRAMES
        for image in cap.images:
            assert image.shape == (649, 850) and image.dtype == np.uint8
        assert cap.centres.shape == (FRAMES, 3) and cap.quats.shape == (FRAMES, 4)
        np.testing.assert_allclose(np.linalg.norm(cap.quats, axis=1), 1.0)
        assert np.all(cap.quats[:, 0] >= 0)
        assert cap.K is None and cap.depths_mm is None
        info = dict(cap.info)
        assert set(info.pop("label_error")) == {"position_median", "rotation_median_deg"}
        assert info == {"source": "synthetic_ultrasound", "preset": preset, "units": "cm",
                        "labels": "known", "pose_origin": "the simulated optical tracker", "crop_box": [150, 62, 555, 555]}


def test_same_seed_same_bytes_other_seed_differs(captures):
    again = render_ultrasound("phantom", FRAMES, seed=3, noise_mm=1.0, passes=1)
    for a, b in zip(captures["phantom"].images, again.images):
        assert a.tobytes() == b.tobytes()
    np.testing.assert_array_equal(captures["phantom"].centres, again.centres)
    other = render_ultrasound("phantom", 2, seed=4, noise_mm=1.0, passes=1)
    assert not np.array_equal(_crop(other.images[0]), _crop(captures["phantom"].images[0]))


def test_crop_box_holds_exactly_the_image(captures):
    for preset, cap in captures.items():
        for image in cap.images:
            # A 4-pixel ring round the box is plain screen background ...
            ring = np.concatenate([
                image[Y0 - 4:Y0, X0 - 4:X0 + W + 4].ravel(), image[Y0 + H:Y0 + H + 4, X0 - 4:X0 + W + 4].ravel(),
                image[Y0:Y0 + H, X0 - 4:X0].ravel(), image[Y0:Y0 + H, X0 + W:X0 + W + 4].ravel(),
            ])
            assert np.all(ring == us._SCREEN_BG), preset
            # ... the rest of the screen has text and graphics, and the box has ultrasound.
            outside = image.copy()
            outside[Y0:Y0 + H, X0:X0 + W] = us._SCREEN_BG
            assert np.sum(outside > 150) > 2000
            crop = _crop(image)
            assert np.mean(crop[:8]) > 60, "the top rows show the probe's near field"
            assert len(np.unique(crop)) > 100
    # The phantom is speckle everywhere: every edge line of the box is textured, and 48-pixel
    # patches have the spread of log-compressed Rayleigh speckle (5.6 dB, 26 grey levels at 55 dB).
    for image in captures["phantom"].images:
        crop = _crop(image).astype(float)
        for line in (crop[0], crop[-1], crop[:, 0], crop[:, -1]):
            assert line.std() > 12 and line.mean() > 60
        spread = [crop[r:r + 48, c:c + 48].std() for r in range(40, 520, 60) for c in range(40, 520, 60)]
        assert 15 < np.median(spread) < 32
    # Only the frame counter and clock change between frames outside the box.
    a, b = captures["phantom"].images[:2]
    changed = np.argwhere(a != b)
    outside = ~((changed[:, 0] >= Y0) & (changed[:, 0] < Y0 + H) & (changed[:, 1] >= X0) & (changed[:, 1] < X0 + W))
    assert np.all(changed[outside, 0] > Y0 + H)


def test_wires_are_bright_where_they_cross_the_plane(captures):
    centres, rotations = _tissue_pose("phantom", FRAMES, 3)
    phantom = us._Phantom()
    bright = []
    for image, centre, R in zip(captures["phantom"].images, centres, rotations):
        crop = _crop(image)
        for lateral, depth, _ in phantom.point_targets(centre, R):
            col = (lateral + FOV_CM / 2) / PIXEL_CM - 0.5  # the module doc's pixel <-> probe frame map
            row = depth / PIXEL_CM - 0.5
            if 3 < col < W - 3 and 3 < row < H - 3:
                bright.append(crop[int(round(row)), int(round(col))])
    assert len(bright) > 10
    assert np.median(bright) > 190 and np.mean(_crop(captures["phantom"].images[0])) < 130


def test_bone_casts_an_acoustic_shadow(captures):
    """Below a bone's surface the image is far darker than above it, and the surface is bright."""
    centres, rotations = _tissue_pose("forearm_1axis", FRAMES, 3)
    forearm = us._Forearm(3)
    scale = H / us._GRID
    checked = 0
    for image, centre, R in zip(captures["forearm_1axis"].images, centres, rotations):
        _, alpha, _ = forearm.properties(us._Plane(centre, R, us._GRID))
        bone = alpha == us._BONE[1]
        crop = _crop(image).astype(float)
        above, below, surface = [], [], []
        for col in np.flatnonzero(bone.any(axis=0))[::4]:
            top = int(np.argmax(bone[:, col])) * scale  # first bone sample, in display rows
            c = int((col + 0.5) * scale)
            if top < 80 or top > H - 120:
                continue
            above.append(crop[int(top - 60):int(top - 20), c].mean())
            below.append(crop[int(top + 30):int(top + 100), c].mean())
            surface.append(crop[int(top - 8):int(top + 4), c].max())
        if len(above) > 10:
            checked += 1
            assert np.mean(below) < 0.25 * np.mean(above)
            assert np.median(surface) > 200
    assert checked >= 2


def test_preset_motion():
    n = 400
    ranges = {}
    for preset in PRESETS:
        centres, rotations = _tissue_pose(preset, n, 3)
        ranges[preset] = (np.ptp(centres, axis=0), np.ptp(_relative_rotvec_deg(preset, rotations), axis=0))
    # forearm_1axis: x sweeps the arm; y, z and the orientation move only by hand jitter.
    pos, rot = ranges["forearm_1axis"]
    assert pos[0] > 9.0 and pos[1] < 0.3 and pos[2] < 0.3 and np.all(rot < 4.0)
    # forearm_fan: the centre stands still while the probe fans, rocks and turns.
    pos, rot = ranges["forearm_fan"]
    assert np.all(pos < 1e-9) and rot[0] > 35.0 and rot[1] > 40.0 and rot[2] > 10.0
    # phantom: rasters x and z on a flat surface, upright, with minimal turning, fanning or rocking.
    pos, rot = ranges["phantom"]
    assert pos[0] > 9.0 and pos[2] > 5.0 and pos[1] < 0.15
    assert np.all(rot < 7.0) and rot[1] > 2.0
    # forearm: all six degrees of freedom, y the least (the probe stays on the skin).
    pos, rot = ranges["forearm"]
    assert pos[0] > 9.0 and pos[2] > 1.5 and 0.05 < pos[1] < 0.5 * pos[2]
    assert rot[1] > 90.0 and rot[0] > 25.0 and rot[2] > 12.0
    # Any frame count samples the same path.
    c5, q5 = probe_path("forearm", 5, 3, 1)
    c9, q9 = probe_path("forearm", 9, 3, 1)
    np.testing.assert_allclose(c5, c9[::2], atol=1e-12)
    np.testing.assert_allclose(q5, q9[::2], atol=1e-12)


@pytest.mark.parametrize("preset", PRESETS)
def test_passes_perform_the_pattern_again_at_the_same_frame_count(preset):
    one, three = probe_states(preset, 1200, 3, 1), probe_states(preset, 1200, 3, 3)
    moving = np.ptp(one, axis=0) > 1e-9  # the fan's face, for one, stays put
    # three passes cover about the range of one, three times as fast between frames
    assert np.all(np.ptp(three, axis=0)[moving] > 0.6 * np.ptp(one, axis=0)[moving])
    speed = np.abs(np.diff(three, axis=0)).mean(0)[moving] / np.abs(np.diff(one, axis=0)).mean(0)[moving]
    assert np.all((speed > 1.8) & (speed < 6.0)) and 2.5 < speed.mean() < 4.0, speed
    if preset == "forearm_1axis":  # one slide along the arm and back per pass
        crossings = np.sum(np.diff(np.sign(three[:, 0] - 9.0)) != 0)
        assert crossings == 6


def test_tracker_noise_is_noise_mm_in_cm():
    n = 4000
    centres, quats = probe_path("forearm", n, 1, 1)
    read_c, read_q = tracker_readings(centres, quats, 1.0, seed=1)
    std = np.std(read_c - centres, axis=0)
    np.testing.assert_allclose(std, 0.1, rtol=0.06)  # 1 mm, in cm
    # Per-axis rotation-vector noise of sigma = 1 mm / 100 mm rad: mean geodesic 2 sigma sqrt(2 / pi).
    expected = math.degrees(2 * 0.01 * math.sqrt(2 / math.pi))
    assert rotation_error_deg(read_q, quats).mean() == pytest.approx(expected, rel=0.05)
    assert np.all(read_q[:, 0] >= 0)
    exact_c, exact_q = tracker_readings(centres, quats, 0.0, seed=1)
    np.testing.assert_allclose(exact_c, centres)
    np.testing.assert_allclose(rotation_error_deg(exact_q, quats), 0.0, atol=1e-5)  # acos near 1


def test_rendered_poses_are_tracker_readings_of_the_path(captures):
    cap = captures["forearm"]
    centres, quats = probe_path("forearm", FRAMES, 3, 1)
    expected_c, expected_q = tracker_readings(centres, quats, 1.0, seed=3)
    np.testing.assert_allclose(cap.centres, expected_c)
    np.testing.assert_allclose(cap.quats, expected_q)
    off = np.abs(cap.centres - centres)
    assert np.all(off < 0.6) and np.any(off > 0.01)


@pytest.mark.parametrize(("kwargs", "key"), [
    ({"preset": "x"},
     "capture.ultrasound.preset: expected one of ['forearm', 'forearm_1axis', 'forearm_fan', 'phantom'], got 'x'"),
    ({"frames": 1}, "capture.ultrasound.frames"),
    ({"frames": 2.5}, "capture.ultrasound.frames"),
    ({"seed": -1}, "capture.seed"),
    ({"noise_mm": -0.5}, "capture.ultrasound.noise_mm"),
    ({"passes": 0}, "capture.ultrasound.passes"),
])
def test_bad_params_name_the_key(kwargs, key):
    args = dict({"preset": "phantom", "frames": 2, "seed": 0, "noise_mm": 1.0, "passes": 1}, **kwargs)
    with pytest.raises(PoseregError, match="^" + key.replace("[", r"\[").replace("]", r"\]")):
        render_ultrasound(**args)


def test_writes_the_raw_layout(tmp_path, captures):
    import cv2

    from posereg import io
    from posereg.capture.layout import write_capture

    info = write_capture(tmp_path / "raw", captures["forearm_1axis"], seed=3)
    assert info["units"] == "cm" and info["crop_box"] == [150, 62, 555, 555] and info["channels"] == 1
    assert not (tmp_path / "raw" / "camera.json").exists() and not info["has_depth"]
    table = io.read_table(tmp_path / "raw" / "capture.csv")
    np.testing.assert_allclose(table[io.POSITION].to_numpy(), captures["forearm_1axis"].centres, rtol=1e-9)
    frame = cv2.imread(str(tmp_path / "raw" / "frames" / "000000.png"), cv2.IMREAD_UNCHANGED)
    np.testing.assert_array_equal(frame, captures["forearm_1axis"].images[0])


def test_the_capture_records_the_tracker_error_of_its_labels():
    cap = render_ultrasound("forearm_fan", 40, seed=3, noise_mm=2.0, passes=1)
    true_c, true_q = probe_path("forearm_fan", 40, 3, 1)
    err = cap.info["label_error"]
    assert err["position_median"] == pytest.approx(np.median(np.linalg.norm(cap.centres - true_c, axis=1)))
    # 2 mm per axis: the median length of a 3-D normal vector is 1.538 sigma = 0.31 cm (loosely, 40 draws)
    assert 0.2 < err["position_median"] < 0.42
    assert err["rotation_median_deg"] == pytest.approx(np.median(rotation_error_deg(cap.quats, true_q)))
