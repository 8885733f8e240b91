"""The synthetic turntable: small NORB's viewing-sphere grid, exact look-at poses, azimuth/elevation."""

import numpy as np
import pytest

from posereg.capture.turntable import (
    AZIMUTHS, DISC_RADIUS, ELEVATIONS, render_turntable, turntable_scene,
)
from posereg.errors import PoseregError
from posereg.geometry import azimuth_elevation, project, quat_to_rotmat

# what params.yaml ships for capture.turntable, beside the sizes each test sets
SHIPPED = {"lightings": 1, "distance": 0.6, "rgb": False, "fov_deg": 32.0}  # params.yaml's
SMALL = {**SHIPPED, "width": 40, "height": 32, "elevations": (30, 50, 70), "azimuths": (0, 20, 180, 340), "lightings": 2}


@pytest.fixture(scope="module")
def small():
    return render_turntable(None, seed=1, **SMALL)


def _circular_diff(a, b):
    return (np.asarray(a) - np.asarray(b) + 180.0) % 360.0 - 180.0


def test_default_grid_is_small_norb():
    assert ELEVATIONS == (30, 35, 40, 45, 50, 55, 60, 65, 70)
    assert AZIMUTHS == tuple(range(0, 341, 20)) and len(AZIMUTHS) == 18
    cap = render_turntable(None, width=16, height=16, seed=0, **SHIPPED)
    assert len(cap.images) == 162
    assert cap.images[0].shape == (16, 16) and cap.images[0].dtype == np.uint8
    az, el = azimuth_elevation(cap.centres)
    pairs = {(round(a) % 360, round(e)) for a, e in zip(az, el)}
    assert pairs == {(a, e) for a in AZIMUTHS for e in ELEVATIONS}


def test_layout_and_columns(small):
    n = 2 * 3 * 4
    assert len(small.images) == len(small.depths_mm) == n
    assert small.images[0].shape == (32, 40) and small.depths_mm[0].dtype == np.float32
    assert small.info["units"] == "m" and small.info["labels"] == "known"
    assert small.info["viewing_sphere"] is True and small.info["source"] == "synthetic_turntable"
    np.testing.assert_array_equal(small.extra_columns["lighting"], np.repeat([0, 1], 12))
    np.testing.assert_array_equal(small.extra_columns["elevation"], np.tile(np.repeat([30, 50, 70], 4), 2))
    np.testing.assert_array_equal(small.extra_columns["azimuth"], np.tile([0, 20, 180, 340], 6))
    np.testing.assert_allclose(small.K, [[small.K[0, 0], 0, 20], [0, small.K[0, 0], 16], [0, 0, 1]])


def test_poses_on_the_sphere_looking_at_the_target(small):
    np.testing.assert_allclose(np.linalg.norm(small.centres, axis=1), 0.6)
    np.testing.assert_allclose(np.linalg.norm(small.quats, axis=1), 1.0)
    assert np.all(small.quats[:, 0] >= 0)
    for centre, q in zip(small.centres, small.quats):
        uv = project(small.K, centre, q, np.zeros((1, 3)))
        np.testing.assert_allclose(uv[0], [20.0, 16.0], atol=1e-9)  # the image centre
        R = quat_to_rotmat(q)
        np.testing.assert_allclose(R[:, 2], -centre / np.linalg.norm(centre), atol=1e-12)  # forward to it
        assert abs(R[2, 0]) < 1e-12 and R[2, 1] < 0  # no roll: image x level, image up is world up


def test_grid_recovered_exactly_from_poses(small):
    az, el = azimuth_elevation(small.centres)
    np.testing.assert_allclose(_circular_diff(az, small.extra_columns["azimuth"]), 0.0, atol=1e-9)
    np.testing.assert_allclose(el, small.extra_columns["elevation"], atol=1e-9)
    assert np.all((az >= 0) & (az < 360))


def test_azimuth_elevation_hand_cases():
    centres = np.array([
        [1, 0, 0], [0, 2, 0], [-3, 0, 0], [0, -1, 0], [1, 1, 0], [1, 0, 1], [-1, -1, -np.sqrt(2)],
        [0, 0, 5], [1, -1e-17, 0],
    ], dtype=float)
    az, el = azimuth_elevation(centres)
    np.testing.assert_allclose(az, [0, 90, 180, 270, 45, 0, 225, 0, 0], atol=1e-12)
    np.testing.assert_allclose(el, [0, 0, 0, 0, 0, 45, -45, 90, 0], atol=1e-12)
    az, el = azimuth_elevation([[3.0, 1.0, 2.0]], target=(2.0, 1.0, 1.0))  # seen from an offset target
    np.testing.assert_allclose([az[0], el[0]], [0.0, 45.0], atol=1e-12)


def test_images_change_with_azimuth_and_lighting(small):
    grey = [im.astype(float) for im in small.images]
    # index = lighting * 12 + elevation * 4 + azimuth
    assert np.abs(grey[0] - grey[1]).mean() > 4.0  # az 0 vs 20
    assert np.abs(grey[0] - grey[2]).mean() > 8.0  # az 0 vs 180
    assert np.abs(grey[0] - grey[4]).mean() > 4.0  # el 30 vs 50
    assert np.abs(grey[0] - grey[12]).mean() > 2.0  # lighting 0 vs 1
    assert all(im.std() > 15 for im in grey)  # textured, not flat


def test_same_seed_same_bytes(small):
    again = render_turntable(None, seed=1, **SMALL)
    assert all(a.tobytes() == b.tobytes() for a, b in zip(small.images, again.images))
    assert all(a.tobytes() == b.tobytes() for a, b in zip(small.depths_mm, again.depths_mm))
    other = render_turntable(None, seed=2, **SMALL)
    assert not np.array_equal(other.images[0], small.images[0])


def test_depth_back_projects_into_the_scene(small):
    scene = turntable_scene(1)
    disc = scene[-1]
    disc_top = disc.centre[2] + disc.size[2]
    inv_k = np.linalg.inv(small.K)
    for depth, centre, q in zip(small.depths_mm[:12], small.centres, small.quats):
        assert depth[16, 20] > 0 and depth[16, 20] < 600  # the ray through the centre meets the object
        v, u = np.nonzero(depth > 0)
        cam = (np.column_stack([u + 0.5, v + 0.5, np.ones(len(u))]) @ inv_k.T) * (depth[v, u, None] / 1000.0)
        world = cam @ quat_to_rotmat(q).T + centre
        assert np.all(np.hypot(world[:, 0], world[:, 1]) < DISC_RADIUS + 1e-6)
        assert np.all(world[:, 2] > disc_top - 0.0201)  # nothing below the disc's underside
        on_disc = np.abs(world[:, 2] - disc_top) < 1e-6
        assert on_disc.mean() > 0.2


def test_frames_subsample_evenly_and_rgb():
    cap = render_turntable(5, width=16, height=16, seed=0, **{**SHIPPED, "rgb": True})
    assert cap.images[0].shape == (16, 16, 3)
    np.testing.assert_array_equal(cap.extra_columns["elevation"], [30, 40, 50, 60, 70])
    assert cap.extra_columns["azimuth"][0] == 0 and cap.extra_columns["azimuth"][-1] == 340


@pytest.mark.parametrize(("kwargs", "key"), [
    ({"frames": 1}, "capture.turntable.frames"),
    ({"frames": 163}, "capture.turntable.frames"),
    ({"lightings": 7}, "capture.turntable.lightings"),
    ({"lightings": 0}, "capture.turntable.lightings"),
    ({"distance": 0.2}, "capture.turntable.distance"),
    ({"elevations": (30, 90)}, "capture.elevations"),
    ({"azimuths": ()}, "capture.azimuths"),
    ({"azimuths": (0, 360)}, "capture.azimuths"),
    ({"elevations": (30, 30)}, "capture.elevations"),
    ({"width": 8}, "capture.turntable.width"),
])
def test_bad_params_name_the_key(kwargs, key):
    with pytest.raises(PoseregError, match="^" + key):
        render_turntable(**dict({"frames": 2, "width": 16, "height": 16, "seed": 0, **SHIPPED}, **kwargs))


def test_writes_the_raw_layout(tmp_path):
    from posereg import io
    from posereg.capture.layout import write_capture

    cap = render_turntable(3, width=16, height=16, seed=0, **SHIPPED)
    info = write_capture(tmp_path / "raw", cap, seed=0)
    assert info["viewing_sphere"] is True and info["has_depth"] and info["frames"] == 3
    table = io.read_table(tmp_path / "raw" / "capture.csv")
    assert list(table["elevation"]) == [30, 50, 70] and "azimuth" in table and "lighting" in table
    depth = io.read_depth(tmp_path / "raw" / "depth" / "000000.png")
    np.testing.assert_allclose(depth, np.round(cap.depths_mm[0]))
    assert (tmp_path / "raw" / "camera.json").exists()


def test_a_network_learns_the_orbit_target_on_views_it_did_not_train_on():
    """The PoseCap thesis's small-NORB task through the trainer: azimuth and elevation regressed, decoded to poses."""
    import torch

    from conftest import PLAIN_TRAIN
    from posereg.inference import predict_standardized
    from posereg.poses import PoseStats
    from posereg.settings import Standardize
    from posereg.training import TrainData, Trainer, resolve_variant

    cap = render_turntable(None, width=48, height=48, seed=0, **SHIPPED)  # the 9 x 18 grid
    order = np.random.default_rng(0).permutation(len(cap.centres))
    train, test = np.sort(order[:113]), np.sort(order[113:])
    stats = PoseStats.fit(cap.centres[train], "m", Standardize("zscore", 0.0, 0.0), None)
    grey = np.stack(cap.images)[..., None]  # (N, H, W, 1): small NORB is grey
    images = torch.from_numpy(grey).permute(0, 3, 1, 2).contiguous()
    targets = torch.from_numpy(np.hstack([stats.standardize(cap.centres), cap.quats])).float()
    params = {"seeds": [0], "loss": "l2", "models": {"v": {"arch": "posenet", "norm": "batch"}},
              "train": {**PLAIN_TRAIN, "optimizer": "adam", "target": "azimuth_elevation_deg", "epochs": 25,
                        "batch_size": 16, "image_size": 48, "lr": 1e-3, "lr_schedule": "cosine", "warmup_steps": 10,
                        "precision": "auto", "threads": 1}}
    arch, options, cfg = resolve_variant(params, "v")
    data = TrainData(images[train], targets[train], np.zeros(len(train), int), stats=stats)
    trainer = Trainer(arch, options, cfg, data, seed=0, variant="v")
    model = trainer.fit().eval()
    pos, _ = trainer.pose_target.decode(predict_standardized(model, images[test]), stats)
    (pa, pe), (ra, re) = azimuth_elevation(pos), azimuth_elevation(cap.centres[test])
    err = np.hypot(_circular_diff(pa, ra), pe - re)
    mean_az, mean_el = np.mean(ra), np.mean(re)  # chance: the mean view for every image
    chance = np.hypot(_circular_diff(np.full_like(ra, mean_az), ra), mean_el - re)
    assert np.median(err) < 0.5 * np.median(chance), (np.median(err), np.median(chance))


def test_capture_turntable_fov_deg_sets_the_camera(tmp_path):
    """params.yaml's capture.turntable.fov_deg reaches the camera: fx = width / 2 / tan(fov / 2)."""
    from dataclasses import replace
    from pathlib import Path

    import yaml

    from posereg import io
    from posereg.capture import capture_source
    from posereg.settings import CaptureSettings

    params = yaml.safe_load((Path(__file__).parents[1] / "params.yaml").read_text())
    params["capture"].update(source="synthetic_turntable")
    params["capture"]["turntable"].update(frames=2, width=32, height=32, fov_deg=40.0)
    cfg = CaptureSettings.of(params)
    capture_source(cfg, tmp_path / "raw")
    camera = io.read_camera(tmp_path / "raw" / "camera.json")
    assert camera["fx"] == pytest.approx(16 / np.tan(np.radians(20)))
    capture_source(replace(cfg, turntable=replace(cfg.turntable, fov_deg=32.0)), tmp_path / "default")
    assert io.read_camera(tmp_path / "default" / "camera.json")["fx"] == pytest.approx(16 / np.tan(np.radians(16)))
